// The constant model of the quadcopter: airframe, rotors, aerodynamics.
//
// Like MuJoCo's mjModel, a QuadParams is built once, validated, and then only read; every
// per-instance quantity (pose, rotor speeds, controller integrators) lives elsewhere.
// Frames: NED world (x north, y east, z down, gravity +z); body x forward, y right,
// z down; thrust acts along -z_B (thesis Eq. 2.1).
#pragma once

#include <array>

namespace quadcrl::sim {

// Rotor numbering of thesis Fig. 2.1 ("x" frame): 1 and 2 are one diagonal pair and spin
// the same way, 3 and 4 the other; 1,3 are in front, 1,4 on the right.
inline constexpr int kRotorCount = 4;

struct QuadParams {
  // Airframe ------------------------------------------------------------------------------
  double mass_kg = 0.42;  // AR.Drone 2.0 with the indoor hull and 1500 mAh battery (thesis §3.4.2)
  // Principal moments of inertia about the centre of mass, kg·m². Estimated from a mass
  // breakdown rather than taken from either public model: four motor/propeller assemblies of
  // 25 g at the rotor positions (Ixx 2.1e-3, Iyy 1.7e-3, Izz 3.8e-3), a 240 g central
  // battery/electronics box 16×7×5 cm (0.15e-3, 0.56e-3, 0.61e-3) and an 80 g hull modelled as
  // a ring of radius 0.22 m (1.9e-3, 1.9e-3, 3.9e-3). The sum lies between the coarse public
  // model diag(6.8, 6.8, 13.6)e-3 and the thin-frame estimate (2–3, 4–5)e-3.
  std::array<double, 3> inertia_kgm2 = {4.2e-3, 4.2e-3, 8.3e-3};
  double gravity_mps2 = 9.81;

  // Rotors, in body coordinates (m); numbering as above.
  std::array<std::array<double, 2>, kRotorCount> rotor_xy_m = {{
      {+0.132, +0.145},  // 1 front right
      {-0.132, -0.145},  // 2 rear left
      {+0.132, -0.145},  // 3 front left
      {-0.132, +0.145},  // 4 rear right
  }};
  // +1: the rotor turns counter-clockwise seen from above, so its drag torque yaws the body
  // nose-right (+z_B in NED); -1 the opposite.
  std::array<int, kRotorCount> rotor_spin = {+1, +1, -1, -1};

  double max_rotor_speed_radps = 28500.0 * 2.0 * 3.14159265358979323846 / 60.0;  // motor shaft
  double min_rotor_speed_radps = 0.0;
  // Thrust-to-weight ratio with all rotors at max_rotor_speed_radps. The thesis quotes an
  // all-up weight of 500 g, which we read as the maximum take-off mass; a flyable quadcopter
  // needs attitude-control headroom above that, and 2.0 is typical of small quadcopters. It
  // fixes k_f below and so the hover speed at max/sqrt(2) ≈ 20,150 rpm.
  double thrust_to_weight = 2.0;
  double torque_to_thrust_m = 0.02;  // k_m / k_f; 0.016–0.025 m on similar vehicles
  double motor_time_constant_s = 0.025;

  // Aerodynamics: linear drag F = -c v on the body's velocity through still air, and a small
  // rotational damping. The translational coefficient gives a terminal speed ≈ 10 m/s at 20°
  // tilt, in line with the AR.Drone's top speed.
  std::array<double, 3> drag_nspm = {0.15, 0.15, 0.25};
  double rotational_drag_nmsprad = 2.0e-4;

  // Derived ---------------------------------------------------------------------------------
  // Thrust coefficient k_f (N per (rad/s)²) from thrust_to_weight at max rotor speed.
  double thrust_coefficient() const;
  double max_rotor_thrust_n() const;
  double hover_rotor_speed_radps() const;  // √(m g / 4 k_f)

  // Throws std::invalid_argument naming the first non-physical field (mass ≤ 0, a
  // non-positive inertia, thrust-to-weight ≤ 1, ...).
  void validate() const;
};

}  // namespace quadcrl::sim
