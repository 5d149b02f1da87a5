// SOINN, single layer (Shen & Hasegawa 2006, as the Hasegawa lab's implementation runs it):
// an incremental topology-learning network that grows a node for an input far from what it
// knows, and otherwise moves its two nearest nodes' edge and weights towards the input.
//
// For each input x: the winner s1 and second winner s2 (nearest nodes); the similarity
// threshold T_i of node i is its largest distance to a neighbour, or — with no neighbour —
// its smallest distance to any other node. x becomes a new node if |x − W_s1| > T_s1 or
// |x − W_s2| > T_s2. Otherwise: the s1–s2 edge is created or reset to age 0; s1's other
// edges age by 1; edges older than age_max are removed, and so are the nodes that removal
// leaves without an edge; s1's win count M grows by 1 and W_s1 moves by (x − W_s1)/M, its
// neighbours by (x − W_j)/(100 M). Every λ inputs the nodes with fewer than eta neighbours
// are deleted (the set is taken first, then deleted: no cascade). Connected components are
// the clusters.
//
// Storage: weights dimension-major (one contiguous row of all nodes per dimension), so the
// nearest-node scan vectorises over nodes; adjacency lists per node. Nothing scans edges per
// input. Not thread-safe.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace quadcrl::policy::soiam {

// Built by name only — SoinnConfig{.lambda = 4000, .age_max = 750}, or field by field —
// because the reference SOINN orders its parameters (λ, age, η) and a positional
// SoinnConfig{4000, 750, 1} would silently swap λ and age_max. The leading tag makes any
// positional initialisation a compile error; the fields follow the reference's order, as
// designated initialisers must.
struct SoinnConfig {
  struct ByNameOnly {
    explicit ByNameOnly() = default;
  };
  [[no_unique_address]] ByNameOnly by_name_only{};
  int lambda = 4000;      // λ
  int age_max = 750;      // Λ_edge (thesis §3.3)
  int eta = 1;            // nodes with fewer neighbours than this are deleted every λ inputs
  void validate() const;  // throws std::invalid_argument
};

struct Edge {
  std::int32_t node;
  std::int32_t age;
};

struct Winners {
  int first = -1, second = -1;
  double first_distance2 = 0, second_distance2 = 0;  // squared
};

class Soinn {
 public:
  Soinn(int dimension, const SoinnConfig& config);

  // Learns one input (dimension() values).
  void learn(std::span<const float> x);

  int dimension() const { return dimension_; }
  int size() const { return static_cast<int>(wins_.size()); }
  std::int64_t edge_count() const;
  std::int64_t inputs_seen() const { return inputs_; }
  const SoinnConfig& config() const { return config_; }

  // Nearest two nodes to x over the dimensions [first, first + count) only (all: 0, dimension()).
  Winners nearest(std::span<const float> x, int first, int count) const;
  // The k nearest nodes over the same dimensions, nearest first, with their squared distances
  // (fewer when the network is smaller); reuses the given vectors.
  void nearest_k(std::span<const float> x, int first, int count, int k, std::vector<int>& nodes,
                 std::vector<float>& distances2) const;
  float weight(int node, int k) const { return weights_[static_cast<std::size_t>(k) * capacity_ + node]; }
  double wins(int node) const { return wins_[node]; }
  const std::vector<Edge>& neighbours(int node) const { return edges_[node]; }
  // The clusters: the connected components.
  int cluster_count() const;
  // The cluster (0 … cluster_count() − 1) of every node.
  std::vector<int> cluster_labels() const;

  // For loading a saved network: appends a node or an edge as they were, refusing what no
  // learning makes (std::invalid_argument): a win count below 1 or not finite, a weight not
  // finite or beyond ±kMaxLoadedWeight, a negative age, more than kMaxLoadedEdgesPerNode
  // edges at a node. add_edge does not look for the edge: give each one once.
  static constexpr float kMaxLoadedWeight = 1e6f;
  static constexpr std::size_t kMaxLoadedEdgesPerNode = 10'000;
  int add_node(std::span<const float> w, double wins);
  void add_edge(int a, int b, int age);
  void set_inputs_seen(std::int64_t n) { inputs_ = n; }

 private:
  void scan(std::span<const float> x, int first, int count) const;  // distances_ of every node
  double threshold2(int node) const;
  double distance2(int a, int b) const;
  void connect(int a, int b);
  void age_edges_of(int node);
  void adapt(int winner, std::span<const float> x);
  void delete_node(int node);
  void delete_sparse_nodes();
  void grow();
  int label_clusters(std::vector<int>& label) const;  // returns the count

  int dimension_;
  SoinnConfig config_;
  std::size_t capacity_ = 0;
  std::vector<float> weights_;            // dimension × capacity_, dimension-major
  std::vector<double> wins_;              // M per node
  std::vector<std::vector<Edge>> edges_;  // adjacency lists (each edge in both lists)
  std::int64_t inputs_ = 0;
  mutable std::vector<float> distances_;  // scratch of scan()
  mutable std::vector<float> own_;        // scratch: one node's weights
};

}  // namespace quadcrl::policy::soiam
