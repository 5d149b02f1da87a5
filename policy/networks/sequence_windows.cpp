#include "policy/networks/sequence_windows.hpp"

#include <algorithm>
#include <stdexcept>

namespace quadcrl::policy {

SequenceWindows::SequenceWindows(int steps, int batch, int window, int every, int offset)
    : steps_(steps), batch_(batch), window_steps_(std::min(window, steps)), every_(every) {
  if (steps < 1 || batch < 1 || window < 1 || every < 1 || offset < 0 || offset >= every)
    throw std::invalid_argument("SequenceWindows: need steps, batch, window, every >= 1 and 0 <= offset < every");
  const int per_sequence = (steps + window_steps_ - 1) / window_steps_;
  // Sequences with fewer windows than the offset keep one of theirs: never an empty batch.
  offset_ = offset % per_sequence;
  kept_ = batch * ((per_sequence - offset_ + every - 1) / every);
}

Eigen::Index SequenceWindows::source(Eigen::Index j) const {
  const Eigen::Index kept = batch();
  const Eigen::Index tau = j / kept, column = j % kept;
  const Eigen::Index k = offset_ + column / batch_ * every_, b = column % batch_;
  const Eigen::Index t = k * window_steps_ + tau;
  return t < steps_ ? t * batch_ + b : -1;
}

template <class S>
void SequenceWindows::gather(const Matrix<S>& packed, Matrix<S>& out) const {
  const Eigen::Index n = static_cast<Eigen::Index>(window_steps_) * batch();
  out.resize(packed.rows(), n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::Index from = source(j);
    if (from >= 0)
      out.col(j) = packed.col(from);
    else
      out.col(j).setZero();
  }
}

template <class S>
void SequenceWindows::gather(std::span<const S> packed, std::vector<S>& out, S pad) const {
  const Eigen::Index n = static_cast<Eigen::Index>(window_steps_) * batch();
  out.resize(static_cast<std::size_t>(n));
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::Index from = source(j);
    out[static_cast<std::size_t>(j)] = from >= 0 ? packed[static_cast<std::size_t>(from)] : pad;
  }
}

template <class S>
void SequenceWindows::initial_states(const NetworkCache<S>& full, RecurrentState<S>& out) const {
  if (full.initial.h.size() == 0) {  // an MLP trunk: no state
    out.h.resize(0, 0);
    out.c.resize(0, 0);
    return;
  }
  const Eigen::Index h = full.initial.h.rows();
  out.h.resize(h, batch());
  out.c.resize(h, batch());
  for (Eigen::Index column = 0; column < batch(); ++column) {
    const Eigen::Index k = offset_ + column / batch_ * every_, b = column % batch_;
    if (k == 0) {
      out.h.col(column) = full.initial.h.col(b);
      out.c.col(column) = full.initial.c.col(b);
    } else {
      const Eigen::Index last = (k * window_steps_ - 1) * batch_ + b;  // the step before the window
      out.h.col(column) = full.trunk_out.col(last);
      out.c.col(column) = full.cell.col(last);
    }
  }
}

template void SequenceWindows::gather(const Matrix<float>&, Matrix<float>&) const;
template void SequenceWindows::gather(std::span<const float>, std::vector<float>&, float) const;
template void SequenceWindows::initial_states(const NetworkCache<float>&, RecurrentState<float>&) const;
template void SequenceWindows::gather(const Matrix<double>&, Matrix<double>&) const;
template void SequenceWindows::gather(std::span<const double>, std::vector<double>&, double) const;
template void SequenceWindows::initial_states(const NetworkCache<double>&, RecurrentState<double>&) const;

}  // namespace quadcrl::policy
