#include "sim/quadcopter/quad_params.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace quadcrl::sim {

double QuadParams::max_rotor_thrust_n() const { return thrust_to_weight * mass_kg * gravity_mps2 / kRotorCount; }

double QuadParams::thrust_coefficient() const { return max_rotor_thrust_n() / (max_rotor_speed_radps * max_rotor_speed_radps); }

double QuadParams::hover_rotor_speed_radps() const {
  return std::sqrt(mass_kg * gravity_mps2 / (kRotorCount * thrust_coefficient()));
}

namespace {

void require(bool ok, const std::string& field, const std::string& rule) {
  if (!ok) throw std::invalid_argument("QuadParams." + field + " " + rule);
}

bool positive(double v) { return std::isfinite(v) && v > 0.0; }

}  // namespace

void QuadParams::validate() const {
  require(positive(mass_kg), "mass_kg", "must be finite and > 0");
  for (double i : inertia_kgm2) require(positive(i), "inertia_kgm2", "entries must be finite and > 0");
  const auto& j = inertia_kgm2;
  require(j[0] + j[1] >= j[2] && j[1] + j[2] >= j[0] && j[0] + j[2] >= j[1], "inertia_kgm2",
          "violates the triangle inequality of a rigid body");
  require(std::isfinite(gravity_mps2) && gravity_mps2 >= 0.0, "gravity_mps2", "must be finite and >= 0");
  for (const auto& r : rotor_xy_m)
    require(std::isfinite(r[0]) && std::isfinite(r[1]) && std::hypot(r[0], r[1]) > 0.0, "rotor_xy_m",
            "entries must be finite and off the centre of mass");
  for (int s : rotor_spin) require(s == 1 || s == -1, "rotor_spin", "entries must be +1 or -1");
  require(positive(max_rotor_speed_radps), "max_rotor_speed_radps", "must be finite and > 0");
  require(std::isfinite(min_rotor_speed_radps) && min_rotor_speed_radps >= 0.0 && min_rotor_speed_radps < max_rotor_speed_radps,
          "min_rotor_speed_radps", "must be in [0, max_rotor_speed_radps)");
  require(std::isfinite(thrust_to_weight) && thrust_to_weight > 1.0, "thrust_to_weight",
          "must be > 1 (the quadcopter must be able to lift itself)");
  require(positive(torque_to_thrust_m), "torque_to_thrust_m", "must be finite and > 0");
  require(positive(motor_time_constant_s), "motor_time_constant_s", "must be finite and > 0");
  for (double c : drag_nspm) require(std::isfinite(c) && c >= 0.0, "drag_nspm", "entries must be finite and >= 0");
  require(std::isfinite(rotational_drag_nmsprad) && rotational_drag_nmsprad >= 0.0, "rotational_drag_nmsprad",
          "must be finite and >= 0");
}

}  // namespace quadcrl::sim
