// Reference model of the bare quadcopter on SUNDIALS CVODE: Eq. 2.1 integrated directly
// (position, velocity, unit quaternion, body rates, and the four motor speeds as states)
// with the Adams method and the fixed-point nonlinear solver, at tight tolerances. It
// shares RotorModel and the drag functions with OdeQuad, so a disagreement between the two
// is an integration error of one of them, not a modelling difference.
//
// Slower than OdeQuad; meant as a yardstick and as `--physics cvode` for hover.
// One instance per environment; not thread-safe; step() does not allocate.
#pragma once

#include <memory>

#include "sim/quadcopter/quad_params.hpp"
#include "sim/quadcopter/quad_physics.hpp"
#include "sim/quadcopter/rotor_model.hpp"

namespace quadcrl::sim {

struct CvodeTolerances {
  double relative = 1e-9;
  double absolute = 1e-10;
};

class CvodeQuad final : public QuadPhysics {
 public:
  explicit CvodeQuad(const QuadParams& params, const CvodeTolerances& tolerances = {});
  ~CvodeQuad() override;
  CvodeQuad(const CvodeQuad&) = delete;
  CvodeQuad& operator=(const CvodeQuad&) = delete;

  void reset(const QuadState& state) override;
  // The motor command is piecewise constant, so each step restarts the integrator at the
  // discontinuity (CVodeReInit) instead of letting its history straddle it.
  void step(const RotorSpeeds& motor_command, const Eigen::Vector3d& external_force_n, double dt_s) override;
  const QuadState& state() const override { return state_; }

 private:
  struct Solver;
  static int right_hand_side(double t, void* y, void* ydot, void* self);
  void write_state_vector();
  void read_state_vector();

  const QuadParams params_;
  const RotorModel rotors_;
  std::unique_ptr<Solver> solver_;
  QuadState state_;
  RotorSpeeds motor_command_{};
  Eigen::Vector3d external_force_n_ = Eigen::Vector3d::Zero();
  double time_s_ = 0.0;
};

}  // namespace quadcrl::sim
