#include "policy/soiam/soinn.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace quadcrl::policy::soiam {

namespace {

std::vector<Edge>::iterator find_edge(std::vector<Edge>& edges, int to) {
  return std::find_if(edges.begin(), edges.end(), [to](const Edge& e) { return e.node == to; });
}

}  // namespace

void SoinnConfig::validate() const {
  if (age_max < 1 || age_max > 100'000'000) throw std::invalid_argument("soinn: age_max must be in [1, 10^8]");
  if (lambda < 1 || lambda > 100'000'000) throw std::invalid_argument("soinn: lambda must be in [1, 10^8]");
  if (eta < 0 || eta > 1000) throw std::invalid_argument("soinn: eta must be in [0, 1000]");
}

Soinn::Soinn(int dimension, const SoinnConfig& config) : dimension_(dimension), config_((config.validate(), config)) {
  if (dimension < 1 || dimension > 4096) throw std::invalid_argument("soinn: dimension must be in [1, 4096]");
  own_.resize(static_cast<std::size_t>(dimension));
}

std::int64_t Soinn::edge_count() const {
  std::int64_t n = 0;
  for (const auto& e : edges_) n += static_cast<std::int64_t>(e.size());
  return n / 2;
}

void Soinn::scan(std::span<const float> x, int first, int count) const {
  const std::size_t n = wins_.size();
  distances_.assign(n, 0.0f);
  float* __restrict__ distance = distances_.data();  // no aliasing: lets GCC vectorise over nodes
  for (int k = first; k < first + count; ++k) {
    const float* __restrict__ row = weights_.data() + static_cast<std::size_t>(k) * capacity_;
    const float xk = x[k];
    for (std::size_t i = 0; i < n; ++i) {
      const float d = row[i] - xk;
      distance[i] += d * d;
    }
  }
}

void Soinn::nearest_k(std::span<const float> x, int first, int count, int k, std::vector<int>& nodes,
                      std::vector<float>& distances2) const {
  scan(x, first, count);
  nodes.clear();
  distances2.clear();
  for (std::size_t i = 0; i < wins_.size(); ++i) {  // insertion into the k best so far
    const float d = distances_[i];
    if (static_cast<int>(nodes.size()) == k && d >= distances2.back()) continue;
    if (static_cast<int>(nodes.size()) == k) {
      nodes.pop_back();
      distances2.pop_back();
    }
    std::size_t at = distances2.size();
    while (at > 0 && distances2[at - 1] > d) --at;
    nodes.insert(nodes.begin() + static_cast<std::ptrdiff_t>(at), static_cast<int>(i));
    distances2.insert(distances2.begin() + static_cast<std::ptrdiff_t>(at), d);
  }
}

Winners Soinn::nearest(std::span<const float> x, int first, int count) const {
  const std::size_t n = wins_.size();
  scan(x, first, count);
  Winners w;
  float best = std::numeric_limits<float>::infinity(), second = best;
  for (std::size_t i = 0; i < n; ++i) {
    const float d = distances_[i];
    if (d < best) {
      second = best;
      w.second = w.first;
      best = d;
      w.first = static_cast<int>(i);
    } else if (d < second) {
      second = d;
      w.second = static_cast<int>(i);
    }
  }
  w.first_distance2 = best;
  w.second_distance2 = second;
  return w;
}

double Soinn::distance2(int a, int b) const {
  double s = 0;
  for (int k = 0; k < dimension_; ++k) {
    const double d = weight(a, k) - weight(b, k);
    s += d * d;
  }
  return s;
}

double Soinn::threshold2(int node) const {
  double t = 0;
  if (!edges_[node].empty()) {
    for (const Edge& e : edges_[node]) t = std::max(t, distance2(node, e.node));
    return t;
  }
  // No neighbour: the nearest other node, by one vectorised scan from the node's own weights.
  for (int k = 0; k < dimension_; ++k) own_[k] = weight(node, k);
  scan(own_, 0, dimension_);
  float nearest = std::numeric_limits<float>::infinity();
  for (int j = 0; j < size(); ++j)
    if (j != node) nearest = std::min(nearest, distances_[j]);
  return nearest;
}

void Soinn::learn(std::span<const float> x) {
  if (static_cast<int>(x.size()) != dimension_)
    throw std::invalid_argument("soinn: an input has " + std::to_string(x.size()) + " values, not " + std::to_string(dimension_));
  ++inputs_;
  if (size() < 2) {
    add_node(x, 1.0);
  } else {
    const Winners w = nearest(x, 0, dimension_);
    if (w.first_distance2 > threshold2(w.first) || w.second_distance2 > threshold2(w.second)) {
      add_node(x, 1.0);
    } else {
      connect(w.first, w.second);
      age_edges_of(w.first);
      // Edges past age_max go, and with them the nodes they leave alone — deleted after the
      // weight update, highest index first, so the indices in use stay valid.
      std::vector<int> orphans;
      auto& mine = edges_[w.first];
      for (auto it = mine.begin(); it != mine.end();) {
        if (it->age <= config_.age_max) {
          ++it;
          continue;
        }
        auto& theirs = edges_[it->node];
        theirs.erase(find_edge(theirs, w.first));
        if (theirs.empty()) orphans.push_back(it->node);
        it = mine.erase(it);
      }
      adapt(w.first, x);
      if (mine.empty()) orphans.push_back(w.first);
      std::sort(orphans.rbegin(), orphans.rend());
      for (int node : orphans) delete_node(node);
    }
  }
  if (inputs_ % config_.lambda == 0) delete_sparse_nodes();
}

void Soinn::connect(int a, int b) {
  if (auto it = find_edge(edges_[a], b); it != edges_[a].end()) {
    it->age = 0;
    find_edge(edges_[b], a)->age = 0;
    return;
  }
  edges_[a].push_back({b, 0});
  edges_[b].push_back({a, 0});
}

void Soinn::age_edges_of(int node) {
  for (Edge& e : edges_[node]) {
    ++e.age;
    find_edge(edges_[e.node], node)->age = e.age;
  }
}

void Soinn::adapt(int winner, std::span<const float> x) {
  wins_[winner] += 1.0;
  const double m = wins_[winner];
  for (int k = 0; k < dimension_; ++k) {
    float* row = weights_.data() + static_cast<std::size_t>(k) * capacity_;
    row[winner] += static_cast<float>((x[k] - row[winner]) / m);
    for (const Edge& e : edges_[winner]) row[e.node] += static_cast<float>((x[k] - row[e.node]) / (100.0 * m));
  }
}

void Soinn::delete_node(int node) {
  for (const Edge& e : edges_[node]) {
    auto& theirs = edges_[e.node];
    theirs.erase(find_edge(theirs, node));
  }
  const int last = size() - 1;
  if (node != last) {  // the last node takes the freed slot
    for (int k = 0; k < dimension_; ++k) weights_[k * capacity_ + node] = weights_[k * capacity_ + last];
    wins_[node] = wins_[last];
    edges_[node] = std::move(edges_[last]);
    for (const Edge& e : edges_[node]) find_edge(edges_[e.node], last)->node = node;
  }
  wins_.pop_back();
  edges_.pop_back();
}

void Soinn::delete_sparse_nodes() {
  std::vector<int> sparse;
  for (int i = 0; i < size(); ++i)
    if (static_cast<int>(edges_[i].size()) < config_.eta) sparse.push_back(i);
  std::sort(sparse.rbegin(), sparse.rend());
  for (int node : sparse) delete_node(node);
}

void Soinn::grow() {
  const std::size_t capacity = std::max<std::size_t>(64, 2 * capacity_);
  std::vector<float> weights(capacity * static_cast<std::size_t>(dimension_));
  for (int k = 0; k < dimension_; ++k) std::copy_n(weights_.data() + k * capacity_, wins_.size(), weights.data() + k * capacity);
  weights_ = std::move(weights);
  capacity_ = capacity;
  distances_.reserve(capacity);
}

int Soinn::add_node(std::span<const float> w, double wins) {
  if (static_cast<int>(w.size()) != dimension_) throw std::invalid_argument("soinn: a node has the wrong dimension");
  // A learned node's wins start at 1 and only grow, and its weights are means of inputs: a
  // non-finite or huge value would make every distance to it NaN or ∞, and no node the nearest.
  if (!(std::isfinite(wins) && wins >= 1.0)) throw std::invalid_argument("soinn: a node's win count is below 1 or not finite");
  for (const float x : w)
    if (!(std::abs(x) <= kMaxLoadedWeight)) throw std::invalid_argument("soinn: a node's weight is not finite or beyond ±10^6");
  if (wins_.size() == capacity_) grow();
  const std::size_t node = wins_.size();
  for (int k = 0; k < dimension_; ++k) weights_[k * capacity_ + node] = w[k];
  wins_.push_back(wins);
  edges_.emplace_back();
  return static_cast<int>(node);
}

void Soinn::add_edge(int a, int b, int age) {
  if (a < 0 || b < 0 || a >= size() || b >= size() || a == b) throw std::invalid_argument("soinn: an edge names no two nodes");
  if (age < 0) throw std::invalid_argument("soinn: an edge's age is negative");
  // Appended without looking for the edge (the loader refuses one given twice): looking
  // would make loading a node of many edges quadratic in them.
  if (edges_[a].size() >= kMaxLoadedEdgesPerNode || edges_[b].size() >= kMaxLoadedEdgesPerNode)
    throw std::invalid_argument("soinn: a node has more than 10^4 edges");
  edges_[a].push_back({b, age});
  edges_[b].push_back({a, age});
}

int Soinn::cluster_count() const {
  std::vector<int> label;
  return label_clusters(label);
}

std::vector<int> Soinn::cluster_labels() const {
  std::vector<int> label;
  label_clusters(label);
  return label;
}

int Soinn::label_clusters(std::vector<int>& label) const {
  label.assign(wins_.size(), -1);
  int count = 0;
  std::vector<int> stack;
  for (int start = 0; start < size(); ++start) {
    if (label[start] >= 0) continue;
    label[start] = count;
    stack.assign(1, start);
    while (!stack.empty()) {
      const int n = stack.back();
      stack.pop_back();
      for (const Edge& e : edges_[n])
        if (label[e.node] < 0) {
          label[e.node] = count;
          stack.push_back(e.node);
        }
    }
    ++count;
  }
  return count;
}

}  // namespace quadcrl::policy::soiam
