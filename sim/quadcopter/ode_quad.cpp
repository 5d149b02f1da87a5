#include "sim/quadcopter/ode_quad.hpp"

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include <ode/ode.h>

namespace quadcrl::sim {

namespace {

constexpr int kMaxContacts = 4;
constexpr double kPlatformSide_m = 0.12;
constexpr double kPlatformThickness_m = 0.01;

void init_ode_once() {
  static const bool initialised = [] {
    if (!dInitODE2(0)) throw std::runtime_error("ODE initialisation (dInitODE2) failed");
    return true;
  }();
  (void)initialised;
}

void set_ode_rotation(dBodyID body, const Eigen::Quaterniond& q) {
  const dQuaternion ode_q = {q.w(), q.x(), q.y(), q.z()};
  dBodySetQuaternion(body, ode_q);
}

Eigen::Matrix3d rotation_of(dBodyID body) {
  const dReal* r = dBodyGetRotation(body);  // row-major 3×4
  Eigen::Matrix3d m;
  m << r[0], r[1], r[2], r[4], r[5], r[6], r[8], r[9], r[10];
  return m;
}

Eigen::Vector3d vec(const dReal* v) { return {v[0], v[1], v[2]}; }

void require_positive(double v, const char* field) {
  if (!std::isfinite(v) || v <= 0.0) throw std::invalid_argument(std::string("PoleParams.") + field + " must be finite and > 0");
}

}  // namespace

double PoleParams::tip_mass_kg() const { return mass_kg * (com_from_base_m - 0.5 * length_m) / (0.5 * length_m); }

double PoleParams::rod_mass_kg() const { return mass_kg - tip_mass_kg(); }

double PoleParams::transverse_inertia_kgm2() const {
  const double rod_offset = 0.5 * length_m - com_from_base_m;
  const double tip_offset = length_m - com_from_base_m;
  return rod_mass_kg() * (length_m * length_m / 12.0 + rod_offset * rod_offset) + tip_mass_kg() * tip_offset * tip_offset;
}

void PoleParams::validate() const {
  require_positive(length_m, "length_m");
  require_positive(mass_kg, "mass_kg");
  require_positive(radius_m, "radius_m");
  require_positive(friction, "friction");
  if (!std::isfinite(mount_height_m) || mount_height_m < 0.0)
    throw std::invalid_argument("PoleParams.mount_height_m must be finite and >= 0");
  if (!(radius_m < 0.5 * length_m))
    throw std::invalid_argument("PoleParams.radius_m must be < length_m / 2 (its ends are rounded)");
  if (!(com_from_base_m >= 0.5 * length_m && com_from_base_m < length_m))
    throw std::invalid_argument("PoleParams.com_from_base_m must be in [length/2, length) (rod plus tip mass)");
}

struct OdeQuad::Ode {
  dWorldID world = nullptr;
  dBodyID body = nullptr;
  dBodyID pole = nullptr;
  dJointID joint = nullptr;
  dGeomID platform = nullptr;
  dGeomID pole_geom = nullptr;
  dJointGroupID contacts = nullptr;
  std::array<dContact, kMaxContacts> contact_scratch{};
  // The world's own step scheduler: ODE's default one is shared by every world, so two
  // worlds stepped on two threads at once would corrupt it.
  dThreadingImplementationID threading = nullptr;

  ~Ode() {
    if (platform) dGeomDestroy(platform);
    if (pole_geom) dGeomDestroy(pole_geom);
    if (contacts) dJointGroupDestroy(contacts);
    if (world) dWorldDestroy(world);  // destroys bodies and joints too
    if (threading) dThreadingFreeImplementation(threading);
  }
};

OdeQuad::OdeQuad(const QuadParams& params, PoleMount mount, const PoleParams& pole)
    : params_(params), pole_(pole), mount_(mount), rotors_(params), ode_(std::make_unique<Ode>()) {
  params.validate();
  if (mount != PoleMount::kNone) pole.validate();
  init_ode_once();

  ode_->world = dWorldCreate();
  ode_->threading = dThreadingAllocateSelfThreadedImplementation();
  if (ode_->threading == nullptr) throw std::runtime_error("ODE: no step scheduler for a world");
  dWorldSetStepThreadingImplementation(ode_->world, dThreadingImplementationGetFunctions(ode_->threading), ode_->threading);
  dWorldSetGravity(ode_->world, 0.0, 0.0, params.gravity_mps2);  // NED: gravity along +z

  ode_->body = dBodyCreate(ode_->world);
  dMass mass;
  dMassSetParameters(&mass, params.mass_kg, 0, 0, 0, params.inertia_kgm2[0], params.inertia_kgm2[1], params.inertia_kgm2[2], 0, 0,
                     0);
  dBodySetMass(ode_->body, &mass);
  dBodySetGyroscopicMode(ode_->body, 1);

  if (mount == PoleMount::kNone) {
    reset(QuadState{});
    return;
  }
  ode_->pole = dBodyCreate(ode_->world);
  const double transverse = pole.transverse_inertia_kgm2();
  const double axial = 0.5 * pole.mass_kg * pole.radius_m * pole.radius_m;
  dMassSetParameters(&mass, pole.mass_kg, 0, 0, 0, transverse, transverse, axial, 0, 0, 0);
  dBodySetMass(ode_->pole, &mass);
  dBodySetGyroscopicMode(ode_->pole, 1);
  if (mount == PoleMount::kFree) {
    ode_->platform = dCreateBox(nullptr, kPlatformSide_m, kPlatformSide_m, kPlatformThickness_m);
    dGeomSetBody(ode_->platform, ode_->body);
    dGeomSetOffsetPosition(ode_->platform, 0, 0, -(pole.mount_height_m - 0.5 * kPlatformThickness_m));
    // The pole's frame has -z pointing from base to top, like the body's; its geometric
    // centre sits (com - length/2) below the centre of mass. Its ends are rounded (a capsule):
    // a flat end stands on a point of its rim when tilted, and ODE's contacts on that rim jump
    // as the tilt turns, walking the foot centimetres across the platform with any friction.
    ode_->pole_geom = dCreateCapsule(nullptr, pole.radius_m, pole.length_m - 2.0 * pole.radius_m);
    dGeomSetBody(ode_->pole_geom, ode_->pole);
    dGeomSetOffsetPosition(ode_->pole_geom, 0, 0, pole.com_from_base_m - 0.5 * pole.length_m);
    ode_->contacts = dJointGroupCreate(0);
  }
  reset(QuadState{});
}

OdeQuad::~OdeQuad() = default;

bool OdeQuad::has_pole() const { return ode_->pole != nullptr; }

void OdeQuad::reset(const QuadState& state) { reset(state, 0.0, 0.0); }

void OdeQuad::reset(const QuadState& state, double pole_tilt_x_rad, double pole_tilt_y_rad) {
  dBodyID body = ode_->body;
  dBodySetPosition(body, state.position_m.x(), state.position_m.y(), state.position_m.z());
  set_ode_rotation(body, state.attitude);
  dBodySetLinearVel(body, state.velocity_mps.x(), state.velocity_mps.y(), state.velocity_mps.z());
  const Eigen::Vector3d w_world = state.attitude * state.body_rate_radps;
  dBodySetAngularVel(body, w_world.x(), w_world.y(), w_world.z());
  dBodySetForce(body, 0, 0, 0);
  dBodySetTorque(body, 0, 0, 0);

  if (ode_->pole) {
    const Eigen::Matrix3d r_body = state.attitude.toRotationMatrix();
    const Eigen::Quaterniond q_pole = state.attitude * Eigen::AngleAxisd(pole_tilt_x_rad, Eigen::Vector3d::UnitX()) *
                                      Eigen::AngleAxisd(pole_tilt_y_rad, Eigen::Vector3d::UnitY());
    const Eigen::Vector3d base = state.position_m + r_body * Eigen::Vector3d(0, 0, -pole_.mount_height_m);
    const Eigen::Vector3d com = base + q_pole * Eigen::Vector3d(0, 0, -pole_.com_from_base_m);
    dBodySetPosition(ode_->pole, com.x(), com.y(), com.z());
    set_ode_rotation(ode_->pole, q_pole);
    // Rigidly moving with the body at first.
    const Eigen::Vector3d v_com = state.velocity_mps + w_world.cross(com - state.position_m);
    dBodySetLinearVel(ode_->pole, v_com.x(), v_com.y(), v_com.z());
    dBodySetAngularVel(ode_->pole, w_world.x(), w_world.y(), w_world.z());
    dBodySetForce(ode_->pole, 0, 0, 0);
    dBodySetTorque(ode_->pole, 0, 0, 0);
    if (mount_ == PoleMount::kJoint) {
      // Joint anchors and axes are stored relative to the bodies when set, so set them anew —
      // on the same joint: creating one allocates inside ODE, and episodes restart often.
      if (!ode_->joint) ode_->joint = dJointCreateUniversal(ode_->world, nullptr);
      dJointAttach(ode_->joint, body, ode_->pole);
      dJointSetUniversalAnchor(ode_->joint, base.x(), base.y(), base.z());
      const Eigen::Vector3d axis1 = r_body.col(0);
      const Eigen::Vector3d axis2 = q_pole * Eigen::Vector3d::UnitY();
      dJointSetUniversalAxis1(ode_->joint, axis1.x(), axis1.y(), axis1.z());
      dJointSetUniversalAxis2(ode_->joint, axis2.x(), axis2.y(), axis2.z());
    }
  }
  state_.rotor_speed_radps = state.rotor_speed_radps;
  read_state();
}

void OdeQuad::step(const RotorSpeeds& motor_command, const Eigen::Vector3d& external_force_n, double dt_s) {
  // Thrust from the rotor speeds at mid-step: second-order in the motor lag, where the
  // start-of-step speeds would lag the CVODE reference by dt/2.
  RotorSpeeds mid = state_.rotor_speed_radps;
  rotors_.advance_motors(mid, motor_command, 0.5 * dt_s);
  const BodyWrench rotor = rotors_.wrench(mid);
  // Σ thrust at the rotor positions equals this wrench about the centre of mass.
  const Eigen::Vector3d torque = rotor.torque_nm + drag_torque_body(params_, state_.body_rate_radps);
  dBodyAddRelForce(ode_->body, rotor.force_n.x(), rotor.force_n.y(), rotor.force_n.z());
  dBodyAddRelTorque(ode_->body, torque.x(), torque.y(), torque.z());
  const Eigen::Vector3d world_force =
      external_force_n + drag_force_world(params_, state_.attitude.toRotationMatrix(), state_.velocity_mps);
  dBodyAddForce(ode_->body, world_force.x(), world_force.y(), world_force.z());

  if (ode_->contacts) {
    dContact* c = ode_->contact_scratch.data();
    const int n = dCollide(ode_->platform, ode_->pole_geom, kMaxContacts, &c[0].geom, sizeof(dContact));
    for (int i = 0; i < n; ++i) {
      c[i].surface.mode = dContactApprox1 | dContactSoftERP | dContactSoftCFM;
      c[i].surface.mu = pole_.friction;
      c[i].surface.soft_erp = 0.2;
      c[i].surface.soft_cfm = 1e-5;
      dJointAttach(dJointCreateContact(ode_->world, ode_->contacts, &c[i]), ode_->body, ode_->pole);
    }
  }
  dWorldStep(ode_->world, dt_s);
  if (ode_->contacts) dJointGroupEmpty(ode_->contacts);

  rotors_.advance_motors(state_.rotor_speed_radps, motor_command, dt_s);
  read_state();
}

void OdeQuad::read_state() {
  state_.position_m = vec(dBodyGetPosition(ode_->body));
  state_.velocity_mps = vec(dBodyGetLinearVel(ode_->body));
  const dReal* q = dBodyGetQuaternion(ode_->body);
  state_.attitude = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  state_.body_rate_radps = state_.attitude.conjugate() * vec(dBodyGetAngularVel(ode_->body));
}

PoleState OdeQuad::pole_state() const {
  if (!ode_->pole) throw std::logic_error("OdeQuad::pole_state: this quadcopter carries no pole");
  const Eigen::Matrix3d r = rotation_of(ode_->pole);
  PoleState s;
  s.com_m = vec(dBodyGetPosition(ode_->pole));
  s.com_velocity_mps = vec(dBodyGetLinearVel(ode_->pole));
  s.base_m = s.com_m + r * Eigen::Vector3d(0, 0, pole_.com_from_base_m);
  s.top_m = s.com_m + r * Eigen::Vector3d(0, 0, -(pole_.length_m - pole_.com_from_base_m));
  return s;
}

void allocate_ode_thread_data() {
  init_ode_once();
  if (!dAllocateODEDataForThread(dAllocateMaskAll)) throw std::runtime_error("ODE: no data for a simulation thread");
}

void free_ode_thread_data() { dCleanupODEAllDataForThread(); }

}  // namespace quadcrl::sim
