// Conjugate gradient for A x = b with A symmetric positive definite, given only as a
// product x ↦ A x (TRPO's damped Fisher matrix). Header-only: the product is a template.
#pragma once

#include <Eigen/Core>

namespace quadcrl::policy {

struct CgResult {
  Eigen::VectorXd x;
  int iterations = 0;
  double residual_norm = 0.0;
};

// Runs at most `iterations` steps from x = 0, stopping early once ‖r‖² < tolerance.
template <class Product>
CgResult conjugate_gradient(Product&& product, const Eigen::VectorXd& b, int iterations, double tolerance = 1e-10) {
  CgResult out;
  out.x = Eigen::VectorXd::Zero(b.size());
  Eigen::VectorXd r = b, p = b, ap(b.size());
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
  return out;
}

}  // namespace quadcrl::policy
