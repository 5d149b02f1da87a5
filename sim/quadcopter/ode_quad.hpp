// The quadcopter in the Open Dynamics Engine (double precision), optionally carrying an
// inverted pole — on a universal joint or resting free on a platform.
//
// Every OdeQuad owns its own dWorld, so create it after any fork (one world per process is
// the rule; several per process are fine). Not thread-safe. step() does not allocate:
// ODE's step arena and the contact group are reused after the first step.
#pragma once

#include <memory>

#include "sim/quadcopter/quad_params.hpp"
#include "sim/quadcopter/quad_physics.hpp"
#include "sim/quadcopter/rotor_model.hpp"

namespace quadcrl::sim {

enum class PoleMount {
  kNone,   // bare quadcopter (hover)
  kJoint,  // pole on a 2-DOF universal joint at the top of the body
  kFree,   // pole standing on its rounded foot on a platform, held only by contact and friction
};

// A pole modelled as a uniform rod plus a small tip marker (the tracked landmark of thesis
// Fig. 5.1) whose masses are chosen so the centre of mass sits `com_from_base_m` up the pole.
struct PoleParams {
  double length_m = 1.15;         // thesis §5.3.1
  double com_from_base_m = 0.62;  // thesis §5.3.1
  double mass_kg = 0.05;
  double radius_m = 0.01;        // also of its rounded ends
  double mount_height_m = 0.03;  // base of the pole above the body's centre of mass (along -z_B)
  double friction = 0.9;         // Coulomb coefficient between pole and platform (kFree)

  double tip_mass_kg() const;
  double rod_mass_kg() const;
  // Moment of inertia about an axis through the centre of mass perpendicular to the pole.
  double transverse_inertia_kgm2() const;
  void validate() const;  // throws std::invalid_argument naming the bad field
};

struct PoleState {
  Eigen::Vector3d com_m = Eigen::Vector3d::Zero();  // world
  Eigen::Vector3d com_velocity_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d base_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d top_m = Eigen::Vector3d::Zero();
};

class OdeQuad final : public QuadPhysics {
 public:
  OdeQuad(const QuadParams& params, PoleMount mount = PoleMount::kNone, const PoleParams& pole = {});
  ~OdeQuad() override;
  OdeQuad(const OdeQuad&) = delete;
  OdeQuad& operator=(const OdeQuad&) = delete;

  void reset(const QuadState& state) override;
  // Same, with the pole tilted from the body's -z_B axis by `pole_tilt_x_rad` about x_B
  // and then `pole_tilt_y_rad` about y_B (ignored without a pole).
  void reset(const QuadState& state, double pole_tilt_x_rad, double pole_tilt_y_rad);
  void step(const RotorSpeeds& motor_command, const Eigen::Vector3d& external_force_n, double dt_s) override;
  const QuadState& state() const override { return state_; }

  bool has_pole() const;
  PoleState pole_state() const;

 private:
  struct Ode;  // ODE handles, kept out of this header
  void read_state();

  const QuadParams params_;
  const PoleParams pole_;
  const PoleMount mount_;
  const RotorModel rotors_;
  std::unique_ptr<Ode> ode_;
  QuadState state_;
};

// ODE's per-thread data (collision) for a thread other than the first to use ODE.
void allocate_ode_thread_data();
void free_ode_thread_data();

}  // namespace quadcrl::sim
