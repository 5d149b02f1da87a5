#include "policy/networks/network.hpp"

#include <cmath>
#include <random>
#include <stdexcept>

#include "policy/networks/narrow_product.hpp"

namespace quadcrl::policy {

namespace {

template <class S>
using ConstMap = Eigen::Map<const Matrix<S>>;
template <class S>
using MutMap = Eigen::Map<Matrix<S>>;

// A dense layer's weights (rows × cols) followed by its bias (rows), at `p`.
template <class S>
struct DenseView {
  ConstMap<S> w;
  Eigen::Map<const Vector<S>> b;
  DenseView(const S* p, int rows, int cols) : w(p, rows, cols), b(p + rows * cols, rows) {}
};

template <class S>
struct DenseGrad {
  MutMap<S> w;
  Eigen::Map<Vector<S>> b;
  DenseGrad(S* p, int rows, int cols) : w(p, rows, cols), b(p + rows * cols, rows) {}
};

std::int64_t dense_count(int rows, int cols) { return static_cast<std::int64_t>(rows) * cols + rows; }

// z = W x + b
template <class S>
void affine(const DenseView<S>& layer, const Matrix<S>& x, Matrix<S>& z) {
  z.noalias() = layer.w * x;
  z.colwise() += layer.b;
}

// For dz = ∂L/∂z: accumulate ∂L/∂W, ∂L/∂b; optionally ∂L/∂x.
template <class S>
void affine_backward(const DenseView<S>& layer, DenseGrad<S> grad, const Matrix<S>& x, const Matrix<S>& dz, Matrix<S>* dx) {
  grad.w.noalias() += dz * x.transpose();
  grad.b += dz.rowwise().sum();
  if (dx) dx->noalias() = layer.w.transpose() * dz;
}

// y += W x for one time step's columns (blocks of whole columns: contiguous), W rows × depth
// at `w`: narrow ones by add_narrow_product, which reads W in place; one column (Eigen's
// GEMV) and wide ones by Eigen.
template <class S, class X, class Y>
void add_step_product(const S* w, int rows, int depth, const X& x, Y&& y) {
  if (x.cols() > 1 && x.cols() <= kNarrowColumns)
    add_narrow_product(w, rows, depth, x.data(), static_cast<int>(x.cols()), y.data());
  else
    y.noalias() += ConstMap<S>(w, rows, depth) * x;
}

// dL/dz from dL/dy for y = tanh(z), in place.
template <class S>
void tanh_backward(const Matrix<S>& y, Matrix<S>& d) {
  d.array() *= S(1) - y.array().square();
}

// The recurrent state step t starts from, reset to zero where an episode starts: the initial
// state at t = 0, else step t − 1 of `sequence`; into its columns of `out`.
template <class S, class Continues>
void masked_previous(const Matrix<S>& initial, const Matrix<S>& sequence, int t, int batch, const Continues& continues_t,
                     Matrix<S>& out) {
  auto column = out.middleCols(static_cast<Eigen::Index>(t) * batch, batch);
  if (t == 0)
    column = initial.array().rowwise() * continues_t;
  else
    column = sequence.middleCols(static_cast<Eigen::Index>(t - 1) * batch, batch).array().rowwise() * continues_t;
}

}  // namespace

Trunk parse_trunk(const std::string& name) {
  if (name == "lstm") return Trunk::kLstm;
  if (name == "mlp") return Trunk::kMlp;
  throw std::invalid_argument("unknown policy network '" + name + "' (expected lstm or mlp)");
}

void NetworkSpec::validate() const {
  constexpr int kMaxWidth = 4096;
  auto check = [](int v, const char* what) {
    if (v < 1 || v > kMaxWidth)
      throw std::invalid_argument(std::string("network ") + what + " must be in [1, " + std::to_string(kMaxWidth) + "]");
  };
  check(input_size, "input size");
  check(hidden_size, "hidden size");
  check(trunk_size, "trunk size");
  check(output_size, "output size");
}

template <class S>
Network<S>::Network(const NetworkSpec& spec) : spec_(spec) {
  spec.validate();
  const int h = spec.trunk_size;
  dense_offset_ = 0;
  trunk_offset_ = dense_count(spec.hidden_size, spec.input_size);
  const std::int64_t trunk = spec.trunk == Trunk::kLstm ? static_cast<std::int64_t>(4 * h) * (spec.hidden_size + h + 1)
                                                        : dense_count(h, spec.hidden_size);
  head_offset_ = trunk_offset_ + trunk;
  parameter_count_ = head_offset_ + dense_count(spec.output_size, h);
}

template <class S>
void Network<S>::initialize(std::span<S> params, std::uint64_t seed, S head_scale) const {
  if (static_cast<std::int64_t>(params.size()) != parameter_count_)
    throw std::invalid_argument("Network::initialize: parameter vector has the wrong size");
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const NetworkSpec& s = spec_;
  auto lecun = [&](S* p, int rows, int cols, double scale) {
    for (std::int64_t k = 0; k < static_cast<std::int64_t>(rows) * cols; ++k)
      p[k] = static_cast<S>(scale * normal(rng) / std::sqrt(static_cast<double>(cols)));
    std::fill(p + static_cast<std::int64_t>(rows) * cols, p + dense_count(rows, cols), S(0));
  };
  lecun(params.data() + dense_offset_, s.hidden_size, s.input_size, 1.0);
  const int h = s.trunk_size;
  if (s.trunk == Trunk::kLstm) {
    std::uniform_real_distribution<double> uniform(-1.0 / std::sqrt(h), 1.0 / std::sqrt(h));
    S* p = params.data() + trunk_offset_;
    const std::int64_t weights = static_cast<std::int64_t>(4 * h) * (s.hidden_size + h);
    for (std::int64_t k = 0; k < weights; ++k) p[k] = static_cast<S>(uniform(rng));
    S* bias = p + weights;
    for (int k = 0; k < 4 * h; ++k) bias[k] = (k >= h && k < 2 * h) ? S(1) : S(0);  // forget gate
  } else {
    lecun(params.data() + trunk_offset_, h, s.hidden_size, 1.0);
  }
  lecun(params.data() + head_offset_, s.output_size, h, static_cast<double>(head_scale));
}

template <class S>
void Network<S>::forward(const S* params, const Matrix<S>& input, int steps, int batch, std::span<const S> continues,
                         const RecurrentState<S>* initial, NetworkCache<S>& c) const {
  const std::int64_t n = static_cast<std::int64_t>(steps) * batch;
  if (input.rows() != spec_.input_size || input.cols() != n || static_cast<std::int64_t>(continues.size()) != n)
    throw std::invalid_argument("Network::forward: input or continues does not match input_size × steps·batch");
  const int h = spec_.trunk_size;
  c.steps = steps;
  c.batch = batch;
  c.input = input;
  c.continues = Eigen::Map<const Eigen::Array<S, 1, Eigen::Dynamic>>(continues.data(), n);

  affine(DenseView<S>(params + dense_offset_, spec_.hidden_size, spec_.input_size), c.input, c.hidden);
  c.hidden = c.hidden.array().tanh();

  if (spec_.trunk == Trunk::kMlp) {
    affine(DenseView<S>(params + trunk_offset_, h, spec_.hidden_size), c.hidden, c.trunk_out);
    c.trunk_out = c.trunk_out.array().tanh();
  } else {
    const S* p = params + trunk_offset_;
    const ConstMap<S> wx(p, 4 * h, spec_.hidden_size);
    const ConstMap<S> wh(p + 4 * h * spec_.hidden_size, 4 * h, h);
    const Eigen::Map<const Vector<S>> b(p + 4 * h * (spec_.hidden_size + h), 4 * h);
    c.gates.noalias() = wx * c.hidden;
    c.gates.colwise() += b;
    c.cell.resize(h, n);
    c.cell_tanh.resize(h, n);
    c.trunk_out.resize(h, n);
    c.previous_h.resize(h, n);
    c.previous_c.resize(h, n);
    if (initial) {
      c.initial = *initial;
    } else {
      c.initial.h.setZero(h, batch);
      c.initial.c.setZero(h, batch);
    }
    for (int t = 0; t < steps; ++t) {
      const auto continues_t = c.continues.segment(static_cast<std::int64_t>(t) * batch, batch);
      masked_previous(c.initial.h, c.trunk_out, t, batch, continues_t, c.previous_h);
      masked_previous(c.initial.c, c.cell, t, batch, continues_t, c.previous_c);
      auto g = c.gates.middleCols(t * batch, batch);
      add_step_product(wh.data(), 4 * h, h, c.previous_h.middleCols(t * batch, batch), g);
      g.topRows(2 * h) = g.topRows(2 * h).array().logistic();
      g.middleRows(2 * h, h) = g.middleRows(2 * h, h).array().tanh();
      g.bottomRows(h) = g.bottomRows(h).array().logistic();
      auto cell = c.cell.middleCols(t * batch, batch);
      cell = g.middleRows(h, h).cwiseProduct(c.previous_c.middleCols(t * batch, batch)) +
             g.topRows(h).cwiseProduct(g.middleRows(2 * h, h));
      c.cell_tanh.middleCols(t * batch, batch) = cell.array().tanh();
      c.trunk_out.middleCols(t * batch, batch) = g.bottomRows(h).cwiseProduct(c.cell_tanh.middleCols(t * batch, batch));
    }
  }
  affine(DenseView<S>(params + head_offset_, spec_.output_size, h), c.trunk_out, c.output);
}

template <class S>
void Network<S>::backward(const S* params, NetworkCache<S>& c, const Matrix<S>& d_output, S* gradient,
                          int truncation_steps) const {
  const int h = spec_.trunk_size, batch = c.batch;
  const DenseView<S> head(params + head_offset_, spec_.output_size, h);
  affine_backward(head, DenseGrad<S>(gradient + head_offset_, spec_.output_size, h), c.trunk_out, d_output, &c.d_trunk);

  if (spec_.trunk == Trunk::kMlp) {
    tanh_backward(c.trunk_out, c.d_trunk);
    affine_backward(DenseView<S>(params + trunk_offset_, h, spec_.hidden_size),
                    DenseGrad<S>(gradient + trunk_offset_, h, spec_.hidden_size), c.hidden, c.d_trunk, &c.d_hidden);
  } else {
    const S* p = params + trunk_offset_;
    S* gp = gradient + trunk_offset_;
    const ConstMap<S> wx(p, 4 * h, spec_.hidden_size);
    const ConstMap<S> wh(p + 4 * h * spec_.hidden_size, 4 * h, h);
    MutMap<S> gwx(gp, 4 * h, spec_.hidden_size);
    MutMap<S> gwh(gp + 4 * h * spec_.hidden_size, 4 * h, h);
    Eigen::Map<Vector<S>> gb(gp + 4 * h * (spec_.hidden_size + h), 4 * h);
    c.d_gates.resize(4 * h, c.trunk_out.cols());
    c.d_step_h.setZero(h, batch);
    c.d_step_c.setZero(h, batch);
    c.recurrent_transposed = wh.transpose();  // the step product runs on Whᵀ in place
    for (int t = c.steps - 1; t >= 0; --t) {
      const auto continues_t = c.continues.segment(static_cast<std::int64_t>(t) * batch, batch);
      const auto g = c.gates.middleCols(t * batch, batch).array();
      const auto i = g.topRows(h), f = g.middleRows(h, h), gg = g.middleRows(2 * h, h), o = g.bottomRows(h);
      const auto ct = c.cell_tanh.middleCols(t * batch, batch).array();
      const auto dh = c.d_trunk.middleCols(t * batch, batch).array() + c.d_step_h.array();
      c.d_step_c.array() += dh * o * (S(1) - ct.square());
      const auto dc = c.d_step_c.array();
      auto dg = c.d_gates.middleCols(t * batch, batch).array();
      dg.topRows(h) = dc * gg * i * (S(1) - i);
      dg.middleRows(h, h) = dc * c.previous_c.middleCols(t * batch, batch).array() * f * (S(1) - f);
      dg.middleRows(2 * h, h) = dc * i * (S(1) - gg.square());
      dg.bottomRows(h) = dh * ct * o * (S(1) - o);
      const auto d_gates_t = c.d_gates.middleCols(t * batch, batch);
      const bool cut = truncation_steps > 0 && t % truncation_steps == 0;
      if (t > 0 && !cut) {
        // Through the masked previous state: the reset at an episode start blocks the gradient.
        c.d_step_c = (c.d_step_c.array() * f).rowwise() * continues_t;
        c.d_step_h.setZero();
        add_step_product(c.recurrent_transposed.data(), h, 4 * h, d_gates_t, c.d_step_h);
        c.d_step_h.array().rowwise() *= continues_t;
      } else {
        c.d_step_h.setZero();
        c.d_step_c.setZero();
      }
    }
    gwh.noalias() += c.d_gates * c.previous_h.transpose();
    gwx.noalias() += c.d_gates * c.hidden.transpose();
    gb += c.d_gates.rowwise().sum();
    c.d_hidden.noalias() = wx.transpose() * c.d_gates;
  }
  tanh_backward(c.hidden, c.d_hidden);
  affine_backward(DenseView<S>(params + dense_offset_, spec_.hidden_size, spec_.input_size),
                  DenseGrad<S>(gradient + dense_offset_, spec_.hidden_size, spec_.input_size), c.input, c.d_hidden,
                  static_cast<Matrix<S>*>(nullptr));
}

template <class S>
void Network<S>::jvp(const S* params, NetworkCache<S>& c, const S* tangent, Matrix<S>& d_output) const {
  const int h = spec_.trunk_size, batch = c.batch;
  // d(hidden) = tanh'(z) (dW x + db)
  affine(DenseView<S>(tangent + dense_offset_, spec_.hidden_size, spec_.input_size), c.input, c.d_hidden);
  tanh_backward(c.hidden, c.d_hidden);

  if (spec_.trunk == Trunk::kMlp) {
    const DenseView<S> layer(params + trunk_offset_, h, spec_.hidden_size);
    affine(DenseView<S>(tangent + trunk_offset_, h, spec_.hidden_size), c.hidden, c.d_trunk);
    c.d_trunk.noalias() += layer.w * c.d_hidden;
    tanh_backward(c.trunk_out, c.d_trunk);
  } else {
    const S* p = params + trunk_offset_;
    const S* tp = tangent + trunk_offset_;
    const ConstMap<S> wx(p, 4 * h, spec_.hidden_size), twx(tp, 4 * h, spec_.hidden_size);
    const ConstMap<S> wh(p + 4 * h * spec_.hidden_size, 4 * h, h), twh(tp + 4 * h * spec_.hidden_size, 4 * h, h);
    const Eigen::Map<const Vector<S>> tb(tp + 4 * h * (spec_.hidden_size + h), 4 * h);
    c.d_gates.noalias() = twx * c.hidden;
    c.d_gates.noalias() += wx * c.d_hidden;
    c.d_gates.noalias() += twh * c.previous_h;
    c.d_gates.colwise() += tb;
    c.d_trunk.resize(h, c.trunk_out.cols());
    c.d_step_h.setZero(h, batch);  // tangent of the previous h, c (the initial state is constant)
    c.d_step_c.setZero(h, batch);
    for (int t = 0; t < c.steps; ++t) {
      const auto continues_t = c.continues.segment(static_cast<std::int64_t>(t) * batch, batch);
      c.d_step_h.array().rowwise() *= continues_t;
      c.d_step_c.array().rowwise() *= continues_t;
      auto dz = c.d_gates.middleCols(t * batch, batch);
      add_step_product(wh.data(), 4 * h, h, c.d_step_h, dz);
      const auto g = c.gates.middleCols(t * batch, batch).array();
      const auto i = g.topRows(h), f = g.middleRows(h, h), gg = g.middleRows(2 * h, h), o = g.bottomRows(h);
      const auto di = dz.topRows(h).array() * i * (S(1) - i);
      const auto df = dz.middleRows(h, h).array() * f * (S(1) - f);
      const auto dgg = dz.middleRows(2 * h, h).array() * (S(1) - gg.square());
      const auto d_o = dz.bottomRows(h).array() * o * (S(1) - o);
      c.d_step_c = (df * c.previous_c.middleCols(t * batch, batch).array() + f * c.d_step_c.array() + di * gg + i * dgg).matrix();
      const auto ct = c.cell_tanh.middleCols(t * batch, batch).array();
      c.d_step_h = (d_o * ct + o * (S(1) - ct.square()) * c.d_step_c.array()).matrix();
      c.d_trunk.middleCols(t * batch, batch) = c.d_step_h;
    }
  }
  const DenseView<S> head(params + head_offset_, spec_.output_size, h);
  affine(DenseView<S>(tangent + head_offset_, spec_.output_size, h), c.trunk_out, d_output);
  d_output.noalias() += head.w * c.d_trunk;
}

template <class S>
void Network<S>::copy_final_state(const NetworkCache<S>& c, RecurrentState<S>& out) const {
  if (spec_.trunk != Trunk::kLstm || c.steps == 0) return;
  const std::int64_t last = static_cast<std::int64_t>(c.steps - 1) * c.batch;
  out.h = c.trunk_out.middleCols(last, c.batch);
  out.c = c.cell.middleCols(last, c.batch);
}

template class Network<float>;
template class Network<double>;

}  // namespace quadcrl::policy
