#include "workers/rollout_exchange.hpp"

#include <algorithm>
#include <stdexcept>

namespace quadcrl::workers {

namespace {

// A rollout as doubles, which hold each float, count and flag exactly: the group's sum of
// one worker's values and the others' zeros is then that worker's values, bit for bit.
class Encoder {
 public:
  explicit Encoder(std::vector<double>& out) : out_(out) {}
  template <class T>
  void put(const T* values, std::size_t n) {
    for (std::size_t k = 0; k < n; ++k) out_.push_back(static_cast<double>(values[k]));
  }
  template <class Container>
  void put(const Container& c) {
    put(c.data(), static_cast<std::size_t>(c.size()));
  }

 private:
  std::vector<double>& out_;
};

class Decoder {
 public:
  explicit Decoder(std::span<const double> in) : in_(in) {}
  template <class T>
  void take(T* values, std::size_t n) {
    if (n > in_.size() - at_) throw std::runtime_error("rollout exchange: a part is shorter than its header says");
    for (std::size_t k = 0; k < n; ++k) values[k] = static_cast<T>(in_[at_ + k]);
    at_ += n;
  }
  template <class Container>
  void take(Container& c) {
    take(c.data(), static_cast<std::size_t>(c.size()));
  }
  double next() {
    double v = 0;
    take(&v, 1);
    return v;
  }

 private:
  std::span<const double> in_;
  std::size_t at_ = 0;
};

void encode(const Rollout& r, std::vector<double>& out) {
  const policy::PolicyBatch& b = r.batch;
  const double header[] = {static_cast<double>(b.steps), static_cast<double>(b.batch),
                           static_cast<double>(b.observations.rows()), static_cast<double>(b.actions.rows()),
                           static_cast<double>(r.raw_observations.cols()), static_cast<double>(r.episode_returns.size()),
                           static_cast<double>(r.env_steps)};
  Encoder e(out);
  e.put(header, std::size(header));
  e.put(b.observations), e.put(b.actions), e.put(b.continues), e.put(b.weights);
  e.put(r.rewards), e.put(r.ends), e.put(r.is_pad);
  e.put(r.raw_observations), e.put(r.episode_returns), e.put(r.episode_steps);
}

void decode(std::span<const double> in, Rollout& r) {
  Decoder d(in);
  policy::PolicyBatch& b = r.batch;
  b.steps = static_cast<int>(d.next());
  b.batch = static_cast<int>(d.next());
  const auto obs_size = static_cast<Eigen::Index>(d.next()), act_size = static_cast<Eigen::Index>(d.next());
  const auto raw_columns = static_cast<Eigen::Index>(d.next());
  const auto episodes = static_cast<std::size_t>(d.next());
  r.env_steps = static_cast<std::int64_t>(d.next());
  const Eigen::Index n = Eigen::Index{b.steps} * b.batch;
  b.observations.resize(obs_size, n), b.actions.resize(act_size, n);
  b.continues.resize(n), b.weights.resize(n), b.advantages.clear();
  r.rewards.resize(n), r.ends.resize(n), r.is_pad.resize(n);
  r.raw_observations.resize(obs_size, raw_columns);
  r.episode_returns.resize(episodes), r.episode_steps.resize(episodes);
  d.take(b.observations), d.take(b.actions), d.take(b.continues), d.take(b.weights);
  d.take(r.rewards), d.take(r.ends), d.take(r.is_pad);
  d.take(r.raw_observations), d.take(r.episode_returns), d.take(r.episode_steps);
}

// Sizes the merge of `parts` and fills it as RolloutCollector fills a batch before packing:
// every sample padding until a part's sample lands on it.
void reset_for(std::span<const Rollout> parts, Rollout& whole) {
  int steps = 0, batch = 0;
  Eigen::Index raw_columns = 0;
  for (const Rollout& p : parts) {
    steps = std::max(steps, p.batch.steps);
    batch += p.batch.batch;
    raw_columns += p.raw_observations.cols();
  }
  const Rollout& first = parts.front();
  policy::PolicyBatch& b = whole.batch;
  b.steps = steps, b.batch = batch;
  const Eigen::Index n = Eigen::Index{steps} * batch;
  b.observations.setZero(first.batch.observations.rows(), n);
  b.actions.setZero(first.batch.actions.rows(), n);
  b.continues.assign(n, 0.0f), b.weights.assign(n, 0.0f), b.advantages.assign(n, 0.0f);
  whole.rewards.assign(n, 0.0f), whole.ends.assign(n, policy::StepEnd::kNone), whole.is_pad.assign(n, 1);
  whole.raw_observations.resize(first.raw_observations.rows(), raw_columns);
  whole.episode_returns.clear(), whole.episode_steps.clear();
  whole.env_steps = 0;
}

}  // namespace

void merge_rollouts(std::span<const Rollout> parts, Rollout& whole) {
  if (parts.empty()) throw std::invalid_argument("merge_rollouts: no parts");
  for (const Rollout& p : parts)
    if (p.batch.observations.rows() != parts.front().batch.observations.rows() ||
        p.batch.actions.rows() != parts.front().batch.actions.rows())
      throw std::invalid_argument("merge_rollouts: the parts' observation or action sizes differ");
  reset_for(parts, whole);
  policy::PolicyBatch& b = whole.batch;
  int first_column = 0;
  Eigen::Index raw_column = 0;
  for (const Rollout& p : parts) {
    for (int t = 0; t < p.batch.steps; ++t)
      for (int e = 0; e < p.batch.batch; ++e) {
        const Eigen::Index from = Eigen::Index{t} * p.batch.batch + e, to = Eigen::Index{t} * b.batch + first_column + e;
        b.observations.col(to) = p.batch.observations.col(from);
        b.actions.col(to) = p.batch.actions.col(from);
        b.continues[to] = p.batch.continues[from];
        b.weights[to] = p.batch.weights[from];
        whole.rewards[to] = p.rewards[from];
        whole.ends[to] = p.ends[from];
        whole.is_pad[to] = p.is_pad[from];
      }
    whole.raw_observations.middleCols(raw_column, p.raw_observations.cols()) = p.raw_observations;
    whole.episode_returns.insert(whole.episode_returns.end(), p.episode_returns.begin(), p.episode_returns.end());
    whole.episode_steps.insert(whole.episode_steps.end(), p.episode_steps.begin(), p.episode_steps.end());
    whole.env_steps += p.env_steps;
    first_column += p.batch.batch;
    raw_column += p.raw_observations.cols();
  }
}

void gather_rollouts(policy::Reducer& reducer, int worker, int workers, const Rollout& mine, Rollout& whole) {
  std::vector<double> encoded;
  encode(mine, encoded);
  std::vector<double> sizes(workers, 0.0);
  sizes[worker] = static_cast<double>(encoded.size());
  reducer.sum(sizes);
  std::vector<std::size_t> offsets(workers + 1, 0);
  for (int w = 0; w < workers; ++w) offsets[w + 1] = offsets[w] + static_cast<std::size_t>(sizes[w]);
  std::vector<double> all(offsets.back(), 0.0);
  std::copy(encoded.begin(), encoded.end(), all.begin() + static_cast<std::ptrdiff_t>(offsets[worker]));
  reducer.sum(all);
  std::vector<Rollout> parts(workers);
  for (int w = 0; w < workers; ++w)
    decode(std::span<const double>(all).subspan(offsets[w], offsets[w + 1] - offsets[w]), parts[w]);
  merge_rollouts(parts, whole);
}

}  // namespace quadcrl::workers
