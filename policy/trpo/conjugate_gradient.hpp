// Conjugate gradient for A x = b with A symmetric positive definite, given only as a
// product x ↦ A x (TRPO's damped Fisher matrix). Header-only: the product is a template.
#pragma once

#include <cmath>
#include <utility>

#include <Eigen/Core>

namespace quadcrl::policy {

struct CgResult {
  Eigen::VectorXd x;
  int iterations = 0;
  double residual_norm = 0.0;
  Eigen::VectorXd r, p, ap;  // scratch: a result reused for the next solve allocates nothing
};

// Runs at most `iterations` steps from x = 0, stopping early once ‖r‖² < tolerance; into `out`.
template <class Product>
void conjugate_gradient(Product&& product, const Eigen::VectorXd& b, int iterations, CgResult& out, double tolerance = 1e-10) {
  out.iterations = 0;
  out.x.setZero(b.size());
  // The scratch is worked on as locals, moved in and back out (no copies): on references into
  // `out`, GCC 12 warns -Waggressive-loop-optimizations inside Eigen's dot product.
  Eigen::VectorXd r = std::move(out.r), p = std::move(out.p), ap = std::move(out.ap);
  r = b;
  p = b;
  ap.resize(b.size());
  double rr = r.squaredNorm();
  for (; out.iterations < iterations && rr >= tolerance; ++out.iterations) {
    product(p, ap);
    const double alpha = rr / p.dot(ap);
    out.x += alpha * p;
    r -= alpha * ap;
    const double rr_next = r.squaredNorm();
    p = r + (rr_next / rr) * p;
    rr = rr_next;
  }
  out.residual_norm = std::sqrt(rr);
  out.r = std::move(r);
  out.p = std::move(p);
  out.ap = std::move(ap);
}

}  // namespace quadcrl::policy
