#include "sim/quadcopter/cvode_quad.hpp"

#include <stdexcept>
#include <string>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

namespace quadcrl::sim {

namespace {

// State vector layout.
constexpr int kPos = 0, kVel = 3, kQuat = 6, kRate = 10, kMotor = 14, kStateSize = 18;
constexpr int kFixedPointAcceleration = 2;  // Anderson acceleration vectors
constexpr long kMaxStepsPerCall = 100000;

void check(int flag, const char* call) {
  if (flag < 0)
    throw std::runtime_error(std::string("CVODE reference model: ") + call + " failed with flag " + std::to_string(flag));
}

}  // namespace

struct CvodeQuad::Solver {
  SUNContext context = nullptr;
  N_Vector y = nullptr;
  SUNNonlinearSolver nonlinear = nullptr;
  void* cvode = nullptr;

  ~Solver() {
    if (cvode) CVodeFree(&cvode);
    if (nonlinear) SUNNonlinSolFree(nonlinear);
    if (y) N_VDestroy(y);
    if (context) SUNContext_Free(&context);
  }
};

CvodeQuad::CvodeQuad(const QuadParams& params, const CvodeTolerances& tolerances)
    : params_(params), rotors_(params), solver_(std::make_unique<Solver>()) {
  params.validate();
  Solver& s = *solver_;
  check(SUNContext_Create(nullptr, &s.context), "SUNContext_Create");
  s.y = N_VNew_Serial(kStateSize, s.context);
  if (!s.y) throw std::runtime_error("CVODE reference model: N_VNew_Serial failed");
  N_VConst(0.0, s.y);
  s.cvode = CVodeCreate(CV_ADAMS, s.context);
  if (!s.cvode) throw std::runtime_error("CVODE reference model: CVodeCreate failed");
  check(CVodeInit(
            s.cvode, [](double t, N_Vector y, N_Vector ydot, void* self) { return right_hand_side(t, y, ydot, self); }, 0.0, s.y),
        "CVodeInit");
  check(CVodeSetUserData(s.cvode, this), "CVodeSetUserData");
  check(CVodeSStolerances(s.cvode, tolerances.relative, tolerances.absolute), "CVodeSStolerances");
  s.nonlinear = SUNNonlinSol_FixedPoint(s.y, kFixedPointAcceleration, s.context);
  if (!s.nonlinear) throw std::runtime_error("CVODE reference model: SUNNonlinSol_FixedPoint failed");
  check(CVodeSetNonlinearSolver(s.cvode, s.nonlinear), "CVodeSetNonlinearSolver");
  check(CVodeSetMaxNumSteps(s.cvode, kMaxStepsPerCall), "CVodeSetMaxNumSteps");
  reset(QuadState{});
}

CvodeQuad::~CvodeQuad() = default;

void CvodeQuad::reset(const QuadState& state) {
  state_ = state;
  state_.attitude.normalize();
  time_s_ = 0.0;
  write_state_vector();
}

void CvodeQuad::step(const RotorSpeeds& motor_command, const Eigen::Vector3d& external_force_n, double dt_s) {
  motor_command_ = motor_command;
  external_force_n_ = external_force_n;
  Solver& s = *solver_;
  check(CVodeReInit(s.cvode, time_s_, s.y), "CVodeReInit");
  check(CVodeSetStopTime(s.cvode, time_s_ + dt_s), "CVodeSetStopTime");
  double reached = time_s_;
  check(CVode(s.cvode, time_s_ + dt_s, s.y, &reached, CV_NORMAL), "CVode");
  time_s_ = reached;
  read_state_vector();
  state_.attitude.normalize();  // remove the drift of the unit-norm constraint
  write_state_vector();
}

int CvodeQuad::right_hand_side(double, void* y_vec, void* ydot_vec, void* self_ptr) {
  const auto& self = *static_cast<const CvodeQuad*>(self_ptr);
  const double* y = N_VGetArrayPointer(static_cast<N_Vector>(y_vec));
  double* dy = N_VGetArrayPointer(static_cast<N_Vector>(ydot_vec));
  const QuadParams& p = self.params_;

  const Eigen::Map<const Eigen::Vector3d> velocity(y + kVel);
  const Eigen::Quaterniond q(y[kQuat], y[kQuat + 1], y[kQuat + 2], y[kQuat + 3]);
  const Eigen::Map<const Eigen::Vector3d> w(y + kRate);
  RotorSpeeds speed;
  for (int i = 0; i < kRotorCount; ++i) speed[i] = y[kMotor + i];

  // The unnormalised quaternion's rotation matrix, scaled back to a rotation.
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  const BodyWrench rotor = self.rotors_.wrench(speed);
  const Eigen::Vector3d force = r * rotor.force_n + drag_force_world(p, r, velocity) + self.external_force_n_ +
                                Eigen::Vector3d(0, 0, p.mass_kg * p.gravity_mps2);
  const Eigen::Vector3d inertia(p.inertia_kgm2[0], p.inertia_kgm2[1], p.inertia_kgm2[2]);
  const Eigen::Vector3d torque = rotor.torque_nm + drag_torque_body(p, w) - w.cross(inertia.cwiseProduct(w));
  const Eigen::Quaterniond q_dot(0.5 * (q * Eigen::Quaterniond(0, w.x(), w.y(), w.z())).coeffs());
  const RotorSpeeds motor_rate = self.rotors_.motor_acceleration(speed, self.motor_command_);

  Eigen::Map<Eigen::Vector3d>(dy + kPos) = velocity;
  Eigen::Map<Eigen::Vector3d>(dy + kVel) = force / p.mass_kg;
  dy[kQuat] = q_dot.w();
  dy[kQuat + 1] = q_dot.x();
  dy[kQuat + 2] = q_dot.y();
  dy[kQuat + 3] = q_dot.z();
  Eigen::Map<Eigen::Vector3d>(dy + kRate) = torque.cwiseQuotient(inertia);
  for (int i = 0; i < kRotorCount; ++i) dy[kMotor + i] = motor_rate[i];
  return 0;
}

void CvodeQuad::write_state_vector() {
  double* y = N_VGetArrayPointer(solver_->y);
  Eigen::Map<Eigen::Vector3d>(y + kPos) = state_.position_m;
  Eigen::Map<Eigen::Vector3d>(y + kVel) = state_.velocity_mps;
  y[kQuat] = state_.attitude.w();
  y[kQuat + 1] = state_.attitude.x();
  y[kQuat + 2] = state_.attitude.y();
  y[kQuat + 3] = state_.attitude.z();
  Eigen::Map<Eigen::Vector3d>(y + kRate) = state_.body_rate_radps;
  for (int i = 0; i < kRotorCount; ++i) y[kMotor + i] = state_.rotor_speed_radps[i];
}

void CvodeQuad::read_state_vector() {
  const double* y = N_VGetArrayPointer(solver_->y);
  state_.position_m = Eigen::Map<const Eigen::Vector3d>(y + kPos);
  state_.velocity_mps = Eigen::Map<const Eigen::Vector3d>(y + kVel);
  state_.attitude = Eigen::Quaterniond(y[kQuat], y[kQuat + 1], y[kQuat + 2], y[kQuat + 3]);
  state_.body_rate_radps = Eigen::Map<const Eigen::Vector3d>(y + kRate);
  for (int i = 0; i < kRotorCount; ++i) state_.rotor_speed_radps[i] = y[kMotor + i];
}

}  // namespace quadcrl::sim
