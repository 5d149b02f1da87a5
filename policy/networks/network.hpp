// Feed-forward and recurrent networks on one flat parameter vector, evaluated over batches
// of sequences, with exact reverse-mode (backpropagation through time) and forward-mode
// (Jacobian-vector product) derivatives.
//
// Data layout: time-major packing of B sequences of T steps into matrices with one column
// per sample, column t·B + b for step t of sequence b. `continues[t·B + b]` is 0 where sequence b
// starts a new episode at step t (the recurrent state is reset to zero there) and 1 where it
// carries on. Padding is not the network's concern: losses weight it to zero.
//
// Parameters are never owned: every call takes a pointer to the flat vector (θ or φ),
// so the same code runs on a private copy or on shared memory. Layers read their
// parameters as Eigen::Map views at fixed offsets; nothing is repacked.
//
// A Network is immutable after construction and may be shared between threads; a
// NetworkCache is per caller. Buffers grow to the largest batch seen and are then reused.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace quadcrl::policy {

template <class S>
using Matrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <class S>
using Vector = Eigen::Matrix<S, Eigen::Dynamic, 1>;

enum class Trunk {
  kLstm,  // dense(tanh) → LSTM, the thesis's network
  kMlp,   // dense(tanh) → dense(tanh)
};

// Parses "lstm" | "mlp"; throws std::invalid_argument otherwise.
Trunk parse_trunk(const std::string& name);
inline std::string trunk_name(Trunk trunk) { return trunk == Trunk::kLstm ? "lstm" : "mlp"; }

struct NetworkSpec {
  Trunk trunk = Trunk::kLstm;
  int input_size = 0;
  int hidden_size = 128;  // the dense layer
  int trunk_size = 128;   // the LSTM, or the second dense layer
  int output_size = 0;    // linear head

  void validate() const;  // throws std::invalid_argument
  bool operator==(const NetworkSpec&) const = default;
};

// The recurrent state of B sequences (empty for an MLP trunk).
template <class S>
struct RecurrentState {
  Matrix<S> h, c;  // trunk_size × B
};

template <class S>
struct NetworkCache {
  int steps = 0, batch = 0;
  Matrix<S> input;                               // input_size × N (a copy: the caller's buffer may change)
  Eigen::Array<S, 1, Eigen::Dynamic> continues;  // 1 × N
  Matrix<S> hidden;                              // dense layer output, hidden_size × N
  Matrix<S> gates;                               // LSTM i, f, g, o after their nonlinearities, 4H × N
  Matrix<S> cell, cell_tanh;                     // LSTM, H × N
  Matrix<S> trunk_out;                           // H × N (LSTM h or second dense output)
  // The LSTM state each step starts from (the previous step's, or the initial state, zeroed
  // where an episode starts), H × N: kept so that the products with it run as one wide GEMM
  // after (backward) or before (jvp) the time loop instead of one narrow GEMM per step.
  Matrix<S> previous_h, previous_c;
  RecurrentState<S> initial;  // H × B
  Matrix<S> output;           // output_size × N
  // Scratch reused by backward() and jvp().
  Matrix<S> d_trunk, d_hidden, d_gates, d_step_h, d_step_c;
  Matrix<S> recurrent_transposed;  // the LSTM's Whᵀ, for backward()'s step products
  Matrix<S> d_output;              // scratch of a caller's loss: its ∂L/∂output (the value loss)
};

template <class S>
class Network {
 public:
  explicit Network(const NetworkSpec& spec);

  const NetworkSpec& spec() const { return spec_; }
  std::int64_t parameter_count() const { return parameter_count_; }

  // Fills `params` (parameter_count() values): LeCun-normal dense weights, uniform
  // ±1/√H LSTM weights with forget-gate bias 1, zero biases, the head scaled by `head_scale`.
  void initialize(std::span<S> params, std::uint64_t seed, S head_scale) const;

  // Evaluates `input` (input_size × steps·batch); the result is cache.output. `initial`
  // may be null (zero state). Keeps everything backward() and jvp() need.
  void forward(const S* params, const Matrix<S>& input, int steps, int batch, std::span<const S> continues,
               const RecurrentState<S>* initial, NetworkCache<S>& cache) const;

  // Adds (∂L/∂θ)ᵀ to `gradient` for d_output = ∂L/∂output (output_size × N), back through
  // time; with truncation_steps > 0 no gradient crosses a multiple of that many steps.
  void backward(const S* params, NetworkCache<S>& cache, const Matrix<S>& d_output, S* gradient, int truncation_steps = 0) const;

  // Forward-mode derivative: the change of cache.output along the parameter direction
  // `tangent` (parameter_count() values), at the point of the last forward().
  void jvp(const S* params, NetworkCache<S>& cache, const S* tangent, Matrix<S>& d_output) const;

  // Copies the recurrent state after the last step of each sequence of the last forward()
  // into `out` (resized once, then reused: rollouts call this every step).
  void copy_final_state(const NetworkCache<S>& cache, RecurrentState<S>& out) const;

 private:
  NetworkSpec spec_;
  std::int64_t dense_offset_ = 0, trunk_offset_ = 0, head_offset_ = 0, parameter_count_ = 0;
};

extern template class Network<float>;
extern template class Network<double>;

}  // namespace quadcrl::policy
