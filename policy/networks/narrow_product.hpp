// y += W·x for a narrow x: the recurrent product of one LSTM time step, whose x has one column
// per sequence of the batch — 8 in a rollout, 1 or 2 in a Fisher subsample. At such widths
// Eigen's GEMM costs more in repacking W on every call than in the product itself; this
// register-tiled loop reads W once, in place (faster at 2–16 columns: bench_policy
// BM_NarrowProduct, docs/benchmarks.md). One column (a GEMV) and wide products belong to Eigen.
//
// All three matrices are column-major and contiguous: W is rows × depth, x depth × cols,
// y rows × cols.
#pragma once

namespace quadcrl::policy {

// The widest x this is meant for; wider ones are done as Eigen does them (the caller's choice).
inline constexpr int kNarrowColumns = 16;

template <class S>
void add_narrow_product(const S* w, int rows, int depth, const S* x, int cols, S* y);

}  // namespace quadcrl::policy
