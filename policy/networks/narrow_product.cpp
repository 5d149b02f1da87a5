#include "policy/networks/narrow_product.hpp"

#include <algorithm>

namespace quadcrl::policy {

namespace {

// Rows per tile: B·kTile accumulators stay in vector registers for B ≤ 8.
constexpr int kTile = 32;
constexpr int kColumnsPerPass = 8;

// Rows r … r + kTile − 1 of y[:, 0..B) += W x[:, 0..B); compile-time sizes keep the B·kTile
// accumulators in registers.
template <class S, int B>
void add_tile(const S* __restrict w, int rows, int depth, const S* __restrict x, S* __restrict y, int r) {
  S acc[B][kTile];
  for (int b = 0; b < B; ++b)
    for (int i = 0; i < kTile; ++i) acc[b][i] = y[b * rows + r + i];
  for (int k = 0; k < depth; ++k) {
    const S* wk = w + static_cast<long>(k) * rows + r;
    for (int b = 0; b < B; ++b) {
      const S xk = x[b * depth + k];
      for (int i = 0; i < kTile; ++i) acc[b][i] += wk[i] * xk;
    }
  }
  for (int b = 0; b < B; ++b)
    for (int i = 0; i < kTile; ++i) y[b * rows + r + i] = acc[b][i];
}

// y[:, 0..B) += W x[:, 0..B): whole tiles, then the rows past the last one.
template <class S, int B>
void add_product_columns(const S* w, int rows, int depth, const S* x, S* y) {
  const int tiled = rows - rows % kTile;
  for (int r = 0; r < tiled; r += kTile) add_tile<S, B>(w, rows, depth, x, y, r);
  for (int b = 0; b < B; ++b)
    for (int i = tiled; i < rows; ++i) {
      S sum = 0;
      for (int k = 0; k < depth; ++k) sum += w[static_cast<long>(k) * rows + i] * x[b * depth + k];
      y[b * rows + i] += sum;
    }
}

template <class S, int B = kColumnsPerPass>
void add_product_dispatch(const S* w, int rows, int depth, const S* x, int cols, S* y) {
  if constexpr (B > 0) {
    if (cols == B) return add_product_columns<S, B>(w, rows, depth, x, y);
    add_product_dispatch<S, B - 1>(w, rows, depth, x, cols, y);
  }
}

}  // namespace

template <class S>
void add_narrow_product(const S* w, int rows, int depth, const S* x, int cols, S* y) {
  for (int c = 0; c < cols; c += kColumnsPerPass) {
    const int width = std::min(kColumnsPerPass, cols - c);
    add_product_dispatch<S>(w, rows, depth, x + static_cast<long>(c) * depth, width, y + static_cast<long>(c) * rows);
  }
}

template void add_narrow_product(const float*, int, int, const float*, int, float*);
template void add_narrow_product(const double*, int, int, const double*, int, double*);

}  // namespace quadcrl::policy
