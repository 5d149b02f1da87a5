// Long sequences cut into short windows that start from stored recurrent states, so that a
// recurrent network runs over B·K columns per time step instead of B (wide GEMMs instead of
// narrow ones; see network.hpp for the packing).
//
// B sequences of T steps become B·K windows of W steps, K = ⌈T/W⌉: window k of sequence b is
// packed sequence k·B + b and holds its steps k·W … k·W + W − 1, the tail past T padded (weight
// 0). Its initial state is the state a full-sequence pass left after step k·W − 1. With the
// states of a pass at the same parameters the windowed outputs equal the full-sequence ones
// (up to float rounding), and gradients through them are backpropagation through time
// truncated every W steps. At other parameters the stored states are an approximation (a
// value fit's later L-BFGS evaluations).
//
// Optionally only every `every`-th window of each sequence is kept (windows k ≡ offset mod
// every; offset mod the windows per sequence, so a short batch still keeps one window of each
// sequence): a subsample in whole windows that does not depend on how the sequences are
// shared among a sync group's workers (the union of their subsamples is the serial one).
//
// A value type; gather() resizes its outputs once, then reuses them.
#pragma once

#include <span>
#include <vector>

#include "policy/networks/network.hpp"

namespace quadcrl::policy {

class SequenceWindows {
 public:
  SequenceWindows() = default;
  // `window` ≥ 1 (one at least as long as the sequences leaves them whole), every ≥ 1,
  // 0 ≤ offset < every.
  SequenceWindows(int steps, int batch, int window, int every = 1, int offset = 0);

  int steps() const { return window_steps_; }  // W
  int batch() const { return kept_; }          // B·K, or the kept ones
  // Nothing to do: the packing as it was (whole sequences, all of them).
  bool identity() const { return window_steps_ == steps_ && batch() == batch_; }

  // The windowed packing of a packed matrix (rows × T·B) or of one value per sample;
  // padding columns get `pad`.
  template <class S>
  void gather(const Matrix<S>& packed, Matrix<S>& out) const;
  template <class S>
  void gather(std::span<const S> packed, std::vector<S>& out, S pad) const;

  // Each window's initial state from a full-sequence pass (its cache after forward()).
  template <class S>
  void initial_states(const NetworkCache<S>& full_pass, RecurrentState<S>& out) const;

 private:
  // The packed column of windowed column j, or −1 for padding.
  Eigen::Index source(Eigen::Index j) const;

  // The i-th kept window is window k = offset_ + (i / B)·every_ of sequence b = i mod B.
  int steps_ = 0, batch_ = 0, window_steps_ = 0, every_ = 1, offset_ = 0, kept_ = 0;
};

}  // namespace quadcrl::policy
