// The L-BFGS fit shared by the value fit and behaviour cloning: LBFGSpp minimises a network's
// loss over its parameters in double, the objective remembers the best point it evaluated
// (BestPoint), and that point — not the solver's last — is written back as floats.
#pragma once

#include <cmath>
#include <exception>
#include <limits>
#include <span>

#include <LBFGS.h>
#include <Eigen/Core>

namespace quadcrl::policy {

struct FitStats {
  double loss_before = 0.0, loss_after = 0.0;  // the first loss evaluated, the best one
  int evaluations = 0;
};

// What an objective keeps of the points L-BFGS evaluates. Sized at construction, so
// recording allocates nothing.
class BestPoint {
 public:
  explicit BestPoint(Eigen::Index parameters) : x_(parameters) {}
  void record(double loss, const Eigen::VectorXd& x) {
    if (evaluations_++ == 0) first_loss_ = loss;
    if (std::isfinite(loss) && loss < loss_) {
      loss_ = loss;
      x_ = x;
    }
  }
  int evaluations() const { return evaluations_; }
  double first_loss() const { return first_loss_; }
  double loss() const { return loss_; }  // +∞ until a finite loss is evaluated
  const Eigen::VectorXd& x() const { return x_; }

 private:
  Eigen::VectorXd x_;
  int evaluations_ = 0;
  double first_loss_ = 0.0, loss_ = std::numeric_limits<double>::infinity();
};

// Minimises `objective` (an LBFGSpp functor whose best() is its BestPoint) from `parameters`
// and leaves the best point evaluated in them; a line search that cannot make progress ends
// the fit early.
template <class Objective>
FitStats minimize_keeping_best(Objective& objective, std::span<float> parameters, const LBFGSpp::LBFGSParam<double>& param) {
  const auto n = static_cast<Eigen::Index>(parameters.size());
  LBFGSpp::LBFGSSolver<double> solver(param);
  Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXf>(parameters.data(), n).cast<double>();
  double fx = 0;
  try {
    solver.minimize(objective, x, fx);
  } catch (const std::exception&) {
    // LBFGSpp throws when its line search cannot make progress; the best point stands.
  }
  const BestPoint& best = objective.best();
  if (std::isfinite(best.loss())) Eigen::Map<Eigen::VectorXf>(parameters.data(), n) = best.x().cast<float>();
  return {best.first_loss(), best.loss(), best.evaluations()};
}

}  // namespace quadcrl::policy
