// The simulated UR5: Bullet btMultiBody world + Cartesian velocity controller (speedl semantics).
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include <Eigen/Dense>
#include <btBulletDynamicsCommon.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include "reach/core/errors.hpp"
#include "reach/sim/sim_arm.hpp"

namespace reach::sim {
namespace {

btVector3 bt(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
Eigen::Vector3d eig(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
btMatrix3x3 bt(const Eigen::Matrix3d& r) {
  return {r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2)};
}
btQuaternion bt_quat(const Eigen::Matrix3d& r) {
  btQuaternion q;
  bt(r).getRotation(q);
  return q;
}
btTransform bt(const Eigen::Isometry3d& t) {
  return btTransform(bt(Eigen::Matrix3d(t.linear())), bt(Eigen::Vector3d(t.translation())));
}

// The Bullet body frame of a link: at its COM, along the principal axes of its inertia.
struct PrincipalFrame {
  Eigen::Isometry3d com_in_link = Eigen::Isometry3d::Identity();
  Eigen::Vector3d inertia_diag = Eigen::Vector3d::Zero();
};
PrincipalFrame principal_frame(const LinkSpec& l) {
  PrincipalFrame p;
  p.com_in_link.translation() = l.com_m;
  const Eigen::Matrix3d& I = l.inertia_kgm2;
  const double off = std::abs(I(0, 1)) + std::abs(I(0, 2)) + std::abs(I(1, 2));
  if (off <= 1e-12 * std::max(1e-30, I.diagonal().cwiseAbs().maxCoeff())) {
    p.inertia_diag = I.diagonal();
    return p;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(I);
  Eigen::Matrix3d V = es.eigenvectors();
  if (V.determinant() < 0) V.col(2) = -V.col(2);
  p.com_in_link.linear() = V;
  p.inertia_diag = es.eigenvalues();
  return p;
}

Eigen::Vector3d rotation_error(const Eigen::Matrix3d& target, const Eigen::Matrix3d& current) {
  const Eigen::AngleAxisd aa(target * current.transpose());
  return aa.axis() * aa.angle();
}

// A joint's limit constraint joins the solver within kLimitEngage_rad of a bound (at 500 Hz and
// pi rad/s a joint moves 6 mrad per step) and leaves it beyond kLimitRelease_rad.
constexpr double kLimitEngage_rad = 0.2;
constexpr double kLimitRelease_rad = 0.3;
constexpr double kAtLimit_rad = 0.01;

double tilt_of(const Eigen::Matrix3d& r) { return std::acos(std::clamp(-r(2, 2), -1.0, 1.0)); }

// btMultiBodyDynamicsWorld without its per-step multibody transform prediction: that only fills
// the link colliders' interpolation transforms, which nothing reads in a world of multibodies and
// static objects (continuous collision is for btRigidBody). Checked: a chain falling onto a box
// follows a bit-identical trajectory through ~9900 contact points with and without it.
class ArmWorld final : public btMultiBodyDynamicsWorld {
public:
  using btMultiBodyDynamicsWorld::btMultiBodyDynamicsWorld;

protected:
  void predictUnconstraintMotion(btScalar dt) override { btDiscreteDynamicsWorld::predictUnconstraintMotion(dt); }
};

// Inverse of a symmetric positive definite 6x6 matrix by Cholesky, A^-1 = L^-T L^-1 (fixed-size
// loops: Eigen's llt().solve(Identity) takes its dynamic-size path here and costs 3x as much).
Matrix6d spd_inverse(const Matrix6d& a) {
  constexpr int n = kNumJoints;
  Matrix6d l = Matrix6d::Zero();
  for (int j = 0; j < n; ++j) {
    double d = a(j, j);
    for (int k = 0; k < j; ++k) d -= l(j, k) * l(j, k);
    l(j, j) = std::sqrt(d);
    for (int i = j + 1; i < n; ++i) {
      double s = a(i, j);
      for (int k = 0; k < j; ++k) s -= l(i, k) * l(j, k);
      l(i, j) = s / l(j, j);
    }
  }
  Matrix6d li = Matrix6d::Zero();  // L^-1, lower triangular
  for (int j = 0; j < n; ++j) {
    li(j, j) = 1.0 / l(j, j);
    for (int i = j + 1; i < n; ++i) {
      double s = 0.0;
      for (int k = j; k < i; ++k) s -= l(i, k) * li(k, j);
      li(i, j) = s / l(i, i);
    }
  }
  Matrix6d inv;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j <= i; ++j) {
      double s = 0.0;
      for (int k = i; k < n; ++k) s += li(k, i) * li(k, j);
      inv(i, j) = inv(j, i) = s;
    }
  return inv;
}

// The arm's joint-space inverse inertia M(q)^-1 at the configuration q_rad it was computed for:
// the velocity response of every joint to a unit impulse on joint i is its column i.
struct JointResponse {
  Vector6d q_rad = Vector6d::Constant(std::numeric_limits<double>::quiet_NaN());
  Matrix6d m_inv = Matrix6d::Zero();
};

// btMultiBodyJointMotor with the same row (velocity target, kd = 1, |impulse| <= effort x step),
// set up more cheaply:
//  - attached to body A only: Bullet's motor names the multibody twice (B = the parent link, with
//    an all-zero Jacobian), which costs a second articulated-body pass per row for a response
//    that is exactly zero;
//  - the row's response (Bullet: one articulated-body pass per row, 6 per step) is column i of
//    M(q)^-1, computed once per step for all six motors from the URDF model (JointResponse).
//    Used only when it was computed for the body's current q; otherwise Bullet's own fill.
// Checked field by field against Bullet's fillMultiBodyConstraint over 20000 steps: identical
// except the response, which agrees to 1e-14 relative (rounding); the arm's q over 40 s of
// motion is bit-identical at every 0.5 s sample, qd within 5e-17 rad/s, motor torques 5e-14 Nm.
class JointVelocityMotor final : public btMultiBodyJointMotor {
public:
  JointVelocityMotor(btMultiBody* body, int link, btScalar max_impulse, const JointResponse* response)
      : btMultiBodyJointMotor(body, link, 0.0, max_impulse), response_(response) {
    m_bodyB = nullptr;
    m_linkB = -1;
  }
  int getIslandIdB() const override { return getIslandIdA(); }
  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override {
    if (m_numDofsFinalized != m_jacSizeBoth) finalizeMultiDof();
    if (m_numDofsFinalized != m_jacSizeBoth || m_maxAppliedImpulse == 0.0) return;
    btMultiBodySolverConstraint& row = rows.expandNonInitializing();
    // No second multibody: the solver sees the fixed solver body (never moves) on side B.
    row.m_solverBodyIdA = data.m_fixedBodyId;
    row.m_solverBodyIdB = data.m_fixedBodyId;
    row.m_angularComponentA.setZero();
    row.m_angularComponentB.setZero();
    const btScalar q = m_bodyA->getJointPosMultiDof(m_linkA)[0];
    const btScalar qd = m_bodyA->getJointVelMultiDof(m_linkA)[0];
    const btScalar pos_term = m_erp * (m_desiredPosition - q) / info.m_timeStep;
    const btScalar rhs = btClamped(m_kp * pos_term + qd + m_kd * (m_desiredVelocity - qd), -m_rhsClamp, m_rhsClamp);
    if (response_current()) fill_row(row, data, rhs);
    else {
      const btVector3 zero(0, 0, 0);
      fillMultiBodyConstraint(row, data, jacobianA(0), nullptr, zero, zero, zero, zero, 0.0, info,
                              -m_maxAppliedImpulse, m_maxAppliedImpulse, false, 1, false, rhs);
    }
    row.m_orgConstraint = this;
    row.m_orgDofIndex = 0;
    const btMultibodyLink& link = m_bodyA->getLink(m_linkA);
    const btVector3 axis = quatRotate(link.m_cachedWorldTransform.getRotation(), link.m_axes[0].m_topVec);
    row.m_contactNormal1.setZero();
    row.m_contactNormal2.setZero();
    row.m_relpos1CrossNormal = axis;
    row.m_relpos2CrossNormal = -axis;
  }

private:
  bool response_current() const {
    if (!response_ || m_bodyA->getNumDofs() != kNumJoints) return false;
    for (int i = 0; i < kNumJoints; ++i)
      if (response_->q_rad[i] != m_bodyA->getLink(i).m_jointPos[0]) return false;
    return true;
  }

  // What fillMultiBodyConstraint computes for a joint-space row on body A alone, with the
  // response taken from M^-1 instead of an articulated-body pass.
  void fill_row(btMultiBodySolverConstraint& row, btMultiBodyJacobianData& data, btScalar desired_velocity) {
    row.m_multiBodyA = m_bodyA;
    row.m_multiBodyB = nullptr;
    row.m_linkA = m_linkA;
    row.m_linkB = m_linkB;
    const int ndof = kNumJoints + 6;
    row.m_deltaVelAindex = m_bodyA->getCompanionId();
    if (row.m_deltaVelAindex < 0) {
      row.m_deltaVelAindex = data.m_deltaVelocities.size();
      m_bodyA->setCompanionId(row.m_deltaVelAindex);
      data.m_deltaVelocities.resize(data.m_deltaVelocities.size() + ndof);
    }
    row.m_jacAindex = data.m_jacobians.size();
    data.m_jacobians.resize(data.m_jacobians.size() + ndof);
    data.m_deltaVelocitiesUnitImpulse.resize(data.m_deltaVelocitiesUnitImpulse.size() + ndof);
    const btScalar* jac_org = jacobianA(0);
    btScalar* jac = &data.m_jacobians[row.m_jacAindex];
    btScalar* delta = &data.m_deltaVelocitiesUnitImpulse[row.m_jacAindex];
    const btScalar* v = m_bodyA->getVelocityVector();
    btScalar denom = 0.0, rel_vel = 0.0;
    for (int i = 0; i < ndof; ++i) {
      jac[i] = jac_org[i];
      delta[i] = i < 6 ? 0.0 : response_->m_inv(i - 6, m_linkA);  // the fixed base does not move
      denom += jac[i] * delta[i];
      rel_vel += v[i] * jac[i];
    }
    row.m_relpos1CrossNormal.setZero();
    row.m_contactNormal1.setZero();
    row.m_relpos2CrossNormal.setZero();
    row.m_contactNormal2.setZero();
    row.m_jacDiagABInv = denom > SIMD_EPSILON ? 1.0 / denom : 0.0;
    row.m_friction = 0.0;
    row.m_appliedImpulse = 0.0;
    row.m_appliedPushImpulse = 0.0;
    row.m_rhs = (desired_velocity - rel_vel) * row.m_jacDiagABInv;  // no position error term for a motor
    row.m_rhsPenetration = 0.0;
    row.m_cfm = 0.0;
    row.m_lowerLimit = -m_maxAppliedImpulse;
    row.m_upperLimit = m_maxAppliedImpulse;
  }

  const JointResponse* response_;
};

}  // namespace

void SimArmConfig::validate() const {
  require_within("physics_rate_hz", physics_rate_hz, 100.0, 10000.0);
  require_within("control_divider", control_divider, 1, 100);
  require_within("solver_iterations", solver_iterations, 1, 1000);
  require_within("gravity_mps2", gravity_mps2, 0.0, 20.0);
  board.validate();
  require_within("board_margin_m", board_margin_m, 0.0, 0.1);
  require_within("pen_length_m", pen_length_m, 0.0, 0.5);
  require_within("pen_height_m", pen_height_m, 0.0, 0.5);
  require(max_tool_speed_mps > 0.0 && max_tool_speed_mps <= kMaxToolSpeedLimit_mps, "max_tool_speed_mps",
          detail::to_text(max_tool_speed_mps), "(0, " + detail::to_text(kMaxToolSpeedLimit_mps) + "]");
  require_within("watchdog_s", watchdog_s, 0.0, kMaxDuration_s);
  require_within("watchdog_stop_accel_mps2", watchdog_stop_accel_mps2, kMinToolAccel_mps2, kMaxToolAccel_mps2);
  require_within("position_gain_per_s", position_gain_per_s, 0.0, 100.0);
  require_within("orientation_gain_per_s", orientation_gain_per_s, 0.0, 100.0);
  require_within("dls_epsilon", dls_epsilon, 0.0, 1.0);
  require_within("dls_lambda_max", dls_lambda_max, 0.0, 1.0);
  require(max_joint_speed_radps > 0.0 && max_joint_speed_radps <= kMaxJointSpeed_radps, "max_joint_speed_radps",
          detail::to_text(max_joint_speed_radps), "(0, pi]");
  if (start_xy_m) {
    const Eigen::Vector2d s = *start_xy_m;
    require(s.x() >= board.x_min_m - board_margin_m && s.x() <= board.x_max_m + board_margin_m &&
                s.y() >= board.y_min_m - board_margin_m && s.y() <= board.y_max_m + board_margin_m,
            "start_xy_m", detail::to_text(s.x()) + "," + detail::to_text(s.y()), "a point on the board");
  }
}

struct SimArm::Impl {
  SimArmConfig cfg;
  Kinematics kin;
  double h = 0.0;  // physics step
  Eigen::Vector3d tcp_in_tip = Eigen::Vector3d::Zero();
  Eigen::Vector4d allowed;  // x_min, x_max, y_min, y_max

  // Bullet world; destroyed in reverse order by ~Impl.
  std::unique_ptr<btDefaultCollisionConfiguration> collision_config;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  std::unique_ptr<btDbvtBroadphase> broadphase;
  std::unique_ptr<btMultiBodyConstraintSolver> solver;
  std::unique_ptr<btMultiBodyDynamicsWorld> world;
  std::unique_ptr<btMultiBody> body;
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::vector<std::unique_ptr<btMultiBodyConstraint>> constraints;  // the motors
  // Joint limits are in the world only while a joint is near one of its bounds: far from them
  // the unilateral rows carry no impulse, and leaving them out halves the solver's rows.
  std::array<std::unique_ptr<btMultiBodyJointLimitConstraint>, kNumJoints> limits;
  std::array<bool, kNumJoints> limit_active{};
  std::array<btMultiBodyJointMotor*, kNumJoints> motors{};
  std::unique_ptr<btCollisionObject> board_object;
  std::array<PrincipalFrame, kNumJoints> link_frames;
  JointResponse response;  // M(q)^-1 for the motors' rows, refreshed every physics step
  btAlignedObjectArray<btQuaternion> scratch_q;
  btAlignedObjectArray<btVector3> scratch_m;

  // Controller state.
  std::uint64_t tick = 0;
  double t_target_s = 0.0;
  Eigen::Vector3d v_target = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_ref = Eigen::Vector3d::Zero();
  Eigen::Vector3d x_ref = Eigen::Vector3d::Zero();
  Eigen::Matrix3d r_des = Eigen::Matrix3d::Identity();
  double accel = kDefaultToolAccel_mps2;
  std::uint64_t command_tick = 0;
  std::uint64_t expire_tick = 0;
  bool has_deadline = false;
  std::uint64_t watchdog_ticks = 0;
  std::uint64_t clamps = 0;
  ArmFlags flags;
  // sigma_min of the last control step's Jacobian; computed on demand when it was above epsilon.
  mutable double sigma_min = 0.0;
  mutable bool sigma_known = true;
  Matrix6d sigma_jacobian = Matrix6d::Zero();
  Vector6d qd_cmd = Vector6d::Zero();
  Vector6d tau_ff = Vector6d::Zero();
  ChainFrames frames;

  SnapshotSink sink;
  double snapshot_period_s = 1.0 / kDefaultSnapshotRate_hz;
  double next_snapshot_s = 0.0;

  explicit Impl(SimArmConfig c)
      : cfg(std::move(c)), kin(load_arm_model(cfg.urdf_path.empty() ? default_urdf_path() : cfg.urdf_path)) {
    h = 1.0 / cfg.physics_rate_hz;
    tcp_in_tip = Eigen::Vector3d(0.0, 0.0, cfg.pen_length_m);
    allowed << cfg.board.x_min_m - cfg.board_margin_m, cfg.board.x_max_m + cfg.board_margin_m,
        cfg.board.y_min_m - cfg.board_margin_m, cfg.board.y_max_m + cfg.board_margin_m;
    watchdog_ticks = static_cast<std::uint64_t>(std::llround(cfg.watchdog_s / h));
    build_world();
    place_at_start();
  }

  ~Impl() {
    for (auto& c : constraints) world->removeMultiBodyConstraint(c.get());
    constraints.clear();
    for (std::size_t i = 0; i < kNumJoints; ++i)
      if (limit_active[i]) world->removeMultiBodyConstraint(limits[i].get());
    if (body) world->removeMultiBody(body.get());
    for (auto& c : colliders) world->removeCollisionObject(c.get());
    if (board_object) world->removeCollisionObject(board_object.get());
    colliders.clear();
    body.reset();
    board_object.reset();
    world.reset();
  }

  void build_world() {
    // Bullet's default pools (4096 manifolds and algorithms, ~6.8 MiB) are sized for scenes of
    // thousands of bodies; one arm over one board needs a few dozen pairs, and a server runs
    // an arm per session (issue 9 soak). A full pool falls back to the heap, so this bounds
    // memory, not behaviour.
    btDefaultCollisionConstructionInfo pools;
    pools.m_defaultMaxPersistentManifoldPoolSize = 64;
    pools.m_defaultMaxCollisionAlgorithmPoolSize = 64;
    collision_config = std::make_unique<btDefaultCollisionConfiguration>(pools);
    dispatcher = std::make_unique<btCollisionDispatcher>(collision_config.get());
    broadphase = std::make_unique<btDbvtBroadphase>();
    solver = std::make_unique<btMultiBodyConstraintSolver>();
    world = std::make_unique<ArmWorld>(dispatcher.get(), broadphase.get(), solver.get(), collision_config.get());
    world->setGravity(btVector3(0, 0, -cfg.gravity_mps2));
    world->setForceUpdateAllAabbs(false);  // with the board asleep (below) only the arm's AABBs are updated
    world->getSolverInfo().m_numIterations = cfg.solver_iterations;
    world->getSolverInfo().m_timeStep = h;
    // Stop iterating once the constraint rows have converged (the default 0 always runs all
    // iterations); the motors converge in a few, which keeps one arm well above 200x real time.
    world->getSolverInfo().m_leastSquaresResidualThreshold = 1e-10;

    const ArmModel& m = kin.model();
    const PrincipalFrame base = principal_frame(m.base);
    body = std::make_unique<btMultiBody>(kNumJoints, m.base.mass_kg, bt(base.inertia_diag), true, false);
    body->setBaseWorldTransform(bt(base.com_in_link));
    for (std::size_t i = 0; i < kNumJoints; ++i) link_frames[i] = principal_frame(m.links[i]);
    for (std::size_t i = 0; i < kNumJoints; ++i) {
      const Eigen::Isometry3d& parent_com = i == 0 ? base.com_in_link : link_frames[i - 1].com_in_link;
      const Eigen::Isometry3d joint_in_parent_com = parent_com.inverse() * m.joints[i].origin;
      const Eigen::Isometry3d& com = link_frames[i].com_in_link;
      const Eigen::Matrix3d this_from_parent = (joint_in_parent_com.linear() * com.linear()).transpose();
      body->setupRevolute(static_cast<int>(i), m.links[i].mass_kg, bt(link_frames[i].inertia_diag),
                          static_cast<int>(i) - 1, bt_quat(this_from_parent),
                          bt(Eigen::Vector3d(com.linear().transpose() * m.joints[i].axis)),
                          bt(Eigen::Vector3d(joint_in_parent_com.translation())),
                          bt(Eigen::Vector3d(com.linear().transpose() * com.translation())), true);
    }
    body->finalizeMultiDof();
    body->setLinearDamping(0.0);
    body->setAngularDamping(0.0);
    body->setHasSelfCollision(false);
    world->addMultiBody(body.get());

    // Colliders on every link (pitfall: without them motors and limits are never solved).
    add_collider(-1, m.base, base.com_in_link, false);
    for (std::size_t i = 0; i < kNumJoints; ++i)
      add_collider(static_cast<int>(i), m.links[i], link_frames[i].com_in_link, i + 1 == kNumJoints);

    for (int i = 0; i < kNumJoints; ++i) {
      const JointSpec& j = m.joints[static_cast<std::size_t>(i)];
      auto motor = std::make_unique<JointVelocityMotor>(body.get(), i, j.max_effort_nm * h, &response);
      motors[static_cast<std::size_t>(i)] = motor.get();
      constraints.push_back(std::move(motor));
      auto& limit = limits[static_cast<std::size_t>(i)];
      limit = std::make_unique<btMultiBodyJointLimitConstraint>(body.get(), i, j.lower_rad, j.upper_rad);
      limit->finalizeMultiDof();
    }
    for (auto& c : constraints) {
      world->addMultiBodyConstraint(c.get());
      c->finalizeMultiDof();
    }

    // The whiteboard: a static box whose top face is the board surface.
    const Board& b = cfg.board;
    shapes.push_back(std::make_unique<btBoxShape>(btVector3(b.depth_m() / 2, b.width_m() / 2, b.thickness_m / 2)));
    board_object = std::make_unique<btCollisionObject>();
    board_object->setCollisionShape(shapes.back().get());
    const Eigen::Vector2d c = b.centre_m();
    board_object->setWorldTransform(
        btTransform(btQuaternion::getIdentity(), btVector3(c.x(), c.y(), b.surface_z_m - b.thickness_m / 2)));
    board_object->setCollisionFlags(board_object->getCollisionFlags() | btCollisionObject::CF_STATIC_OBJECT);
    world->addCollisionObject(board_object.get(), btBroadphaseProxy::StaticFilter, btBroadphaseProxy::DefaultFilter);
    // Static: its AABB need not be recomputed every step (what Bullet does for static rigid bodies).
    board_object->setActivationState(ISLAND_SLEEPING);
  }

  void add_collider(int link, const LinkSpec& spec, const Eigen::Isometry3d& com_in_link, bool with_pen) {
    auto compound = std::make_unique<btCompoundShape>();
    const Eigen::Isometry3d link_in_com = com_in_link.inverse();
    for (const Cylinder& cyl : spec.collision) {
      shapes.push_back(std::make_unique<btCylinderShapeZ>(btVector3(cyl.radius_m, cyl.radius_m, cyl.length_m / 2)));
      compound->addChildShape(bt(Eigen::Isometry3d(link_in_com * cyl.frame)), shapes.back().get());
    }
    // The pen's collider stops 10 mm short of the tip, so the tip writes without contact forces.
    const double pen_body_m = cfg.pen_length_m - 0.01;
    if (with_pen && pen_body_m > 0.0) {
      shapes.push_back(std::make_unique<btCylinderShapeZ>(btVector3(0.006, 0.006, pen_body_m / 2)));
      const Eigen::Isometry3d pen = kin.model().tip_in_last_link * Eigen::Translation3d(0.0, 0.0, pen_body_m / 2);
      compound->addChildShape(bt(Eigen::Isometry3d(link_in_com * pen)), shapes.back().get());
    }
    if (compound->getNumChildShapes() == 0) {
      shapes.push_back(std::make_unique<btSphereShape>(0.01));
      compound->addChildShape(btTransform::getIdentity(), shapes.back().get());
    }
    auto col = std::make_unique<btMultiBodyLinkCollider>(body.get(), link);
    col->setCollisionShape(compound.get());
    shapes.push_back(std::move(compound));
    world->addCollisionObject(col.get(), btBroadphaseProxy::DefaultFilter, btBroadphaseProxy::StaticFilter);
    if (link < 0) body->setBaseCollider(col.get());
    else body->getLink(link).m_collider = col.get();
    colliders.push_back(std::move(col));
  }

  void place_at_start() {
    const Eigen::Vector2d xy = cfg.start_xy_m.value_or(cfg.board.centre_m());
    r_des = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();  // tool z down, tool x = base x
    x_ref = Eigen::Vector3d(xy.x(), xy.y(), cfg.board.surface_z_m + cfg.pen_height_m);
    Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
    target.linear() = r_des;
    target.translation() = x_ref;
    const std::optional<Vector6d> q = solve_ik(kin, target, tcp_in_tip, ur5_home_q_rad());
    if (!q)
      throw InvalidArgument("start_xy_m", detail::to_text(xy.x()) + "," + detail::to_text(xy.y()),
                            "a point the tool can reach pointing down");
    for (int i = 0; i < kNumJoints; ++i) {
      body->setJointPos(i, (*q)[i]);
      body->setJointVel(i, 0.0);
    }
    body->forwardKinematics(scratch_q, scratch_m);
    body->updateCollisionObjectWorldTransforms(scratch_q, scratch_m);
    kin.frames(*q, frames);
    sigma_min = dls_solve(Kinematics::jacobian(frames, frames.tip * tcp_in_tip), Vector6d::Zero(), cfg.dls_epsilon,
                          cfg.dls_lambda_max).sigma_min;
  }

  Vector6d joint_positions() const {
    Vector6d q;
    for (int i = 0; i < kNumJoints; ++i) q[i] = body->getJointPos(i);
    return q;
  }
  Vector6d joint_velocities() const {
    Vector6d qd;
    for (int i = 0; i < kNumJoints; ++i) qd[i] = body->getJointVel(i);
    return qd;
  }

  void update_reference(double dt) {
    const bool active = v_target.squaredNorm() > 0.0 || v_ref.squaredNorm() > 0.0;
    if (has_deadline && tick >= expire_tick) {
      v_target.setZero();
      has_deadline = false;
    }
    if (active && watchdog_ticks > 0 && tick - command_tick >= watchdog_ticks && !flags.watchdog_tripped) {
      v_target.setZero();
      has_deadline = false;
      accel = cfg.watchdog_stop_accel_mps2;
      flags.watchdog_tripped = true;
    }
    Eigen::Vector3d dv = v_target - v_ref;
    const double lim = accel * dt;
    if (dv.norm() > lim) dv *= lim / dv.norm();
    v_ref += dv;
    x_ref.head<2>() += v_ref.head<2>() * dt;
    bool clamped = false;
    for (int a = 0; a < 2; ++a) {
      const double lo = allowed[2 * a], hi = allowed[2 * a + 1];
      if (x_ref[a] < lo) {
        x_ref[a] = lo;
        v_ref[a] = std::max(0.0, v_ref[a]);
        clamped = true;
      } else if (x_ref[a] > hi) {
        x_ref[a] = hi;
        v_ref[a] = std::min(0.0, v_ref[a]);
        clamped = true;
      }
    }
    if (clamped && !flags.at_boundary) ++clamps;
    flags.at_boundary = clamped;
    flags.moving = v_target.squaredNorm() > 0.0 || v_ref.squaredNorm() > 0.0;
  }

  void control(double dt) {
    update_reference(dt);
    const Eigen::Vector3d p = frames.tip * tcp_in_tip;
    Vector6d twist;
    twist.head<3>() = v_ref + cfg.position_gain_per_s * (x_ref - p);
    twist.tail<3>() = cfg.orientation_gain_per_s * rotation_error(r_des, frames.tip.linear());
    const Matrix6d J = Kinematics::jacobian(frames, p);
    // sigma_min >= epsilon  <=>  J J^T - epsilon^2 I is positive semi-definite. When a Cholesky
    // factorisation proves it, the DLS has no damping whatever sigma_min's exact value, so its
    // eigen-solve (the controller's largest cost) waits until state() asks for it.
    const Eigen::LLT<Matrix6d> above(J * J.transpose() - cfg.dls_epsilon * cfg.dls_epsilon * Matrix6d::Identity());
    DlsResult d;
    if (above.info() == Eigen::Success) {
      d = dls_solve_given_sigma(J, twist, cfg.dls_epsilon, cfg.dls_epsilon, cfg.dls_lambda_max);
      sigma_jacobian = J;
      sigma_known = false;
    } else {
      d = dls_solve(J, twist, cfg.dls_epsilon, cfg.dls_lambda_max);
      sigma_min = d.sigma_min;
      sigma_known = true;
    }
    flags.near_singularity = sigma_known && sigma_min < cfg.dls_epsilon;
    qd_cmd = d.qd;
    double scale = 1.0;
    const ArmModel& m = kin.model();
    for (int i = 0; i < kNumJoints; ++i) {
      const double lim = std::min(cfg.max_joint_speed_radps, m.joints[static_cast<std::size_t>(i)].max_speed_radps);
      scale = std::min(scale, lim / std::max(std::abs(qd_cmd[i]), 1e-300));
    }
    flags.joint_speed_scaled = scale < 1.0;
    if (scale < 1.0) qd_cmd *= scale;
    for (int i = 0; i < kNumJoints; ++i) motors[static_cast<std::size_t>(i)]->setVelocityTarget(qd_cmd[i], 1.0);
  }

  void update_limits(const Vector6d& q) {
    const ArmModel& m = kin.model();
    for (std::size_t i = 0; i < kNumJoints; ++i) {
      const double qi = q[static_cast<Eigen::Index>(i)];
      const double margin = std::min(qi - m.joints[i].lower_rad, m.joints[i].upper_rad - qi);
      if (!limit_active[i] && margin < kLimitEngage_rad) {
        world->addMultiBodyConstraint(limits[i].get());
        limit_active[i] = true;
      } else if (limit_active[i] && margin > kLimitRelease_rad) {
        world->removeMultiBodyConstraint(limits[i].get());
        limit_active[i] = false;
      }
    }
  }

  void physics_step() {
    const Vector6d q = joint_positions();
    update_limits(q);
    kin.frames(q, frames);
    response.q_rad = q;
    response.m_inv = spd_inverse(kin.mass_matrix(frames));
    if (tick % static_cast<std::uint64_t>(cfg.control_divider) == 0) {
      control(h * cfg.control_divider);
      // Gravity feed-forward, refreshed with the controller (the arm moves < 1 mrad per control
      // period) and re-applied every step: Bullet clears joint torques after each step.
      if (cfg.gravity_feed_forward)
        tau_ff = kin.holding_torques(frames, Eigen::Vector3d(0.0, 0.0, -cfg.gravity_mps2));
    }
    if (cfg.gravity_feed_forward)
      for (int i = 0; i < kNumJoints; ++i) body->addJointTorque(i, tau_ff[i]);
    world->stepSimulation(h, 0);
    ++tick;
  }

  ArmState snapshot() const {
    ArmState s;
    s.t_s = static_cast<double>(tick) * h;
    s.q_rad = joint_positions();
    s.qd_radps = joint_velocities();
    ChainFrames f;
    kin.frames(s.q_rad, f);
    const Eigen::Vector3d p = f.tip * tcp_in_tip;
    s.tcp_pose = f.tip * Eigen::Translation3d(tcp_in_tip);
    s.tcp_velocity_mps = (Kinematics::jacobian(f, p) * s.qd_radps).head<3>();
    s.reference_velocity_mps = v_ref;
    s.tilt_rad = tilt_of(f.tip.linear());
    if (!sigma_known) {
      sigma_min = smallest_singular_value(sigma_jacobian);
      sigma_known = true;
    }
    s.sigma_min = sigma_min;
    s.boundary_clamps = clamps;
    s.flags = flags;
    const ArmModel& m = kin.model();
    for (std::size_t i = 0; i < kNumJoints; ++i) {
      const double qi = s.q_rad[static_cast<Eigen::Index>(i)];
      if (qi < m.joints[i].lower_rad + kAtLimit_rad || qi > m.joints[i].upper_rad - kAtLimit_rad)
        s.flags.at_joint_limit = true;
    }
    return s;
  }
};

SimArm::SimArm(SimArmConfig config) {
  config.validate();
  impl_ = std::make_unique<Impl>(std::move(config));
}
SimArm::~SimArm() = default;

void SimArm::speedl(const Eigen::Vector3d& v_base_mps, double accel_mps2, double duration_s) {
  check_speedl_arguments(v_base_mps, accel_mps2, duration_s);
  Impl& m = *impl_;
  Eigen::Vector3d v = v_base_mps;
  v.z() = 0.0;
  const double n = v.norm();
  m.flags.speed_capped = n > m.cfg.max_tool_speed_mps;
  if (m.flags.speed_capped) v *= m.cfg.max_tool_speed_mps / n;
  m.v_target = v;
  m.accel = accel_mps2;
  m.command_tick = m.tick;
  m.has_deadline = duration_s > 0.0;
  m.expire_tick = m.tick + static_cast<std::uint64_t>(std::llround(duration_s / m.h));
  m.flags.watchdog_tripped = false;
  m.flags.moving = m.v_target.squaredNorm() > 0.0 || m.v_ref.squaredNorm() > 0.0;
}

void SimArm::stopl(double accel_mps2) {
  require_within("accel_mps2", accel_mps2, kMinToolAccel_mps2, kMaxToolAccel_mps2);
  Impl& m = *impl_;
  m.v_target.setZero();
  m.accel = accel_mps2;
  m.has_deadline = false;
  m.command_tick = m.tick;
}

void SimArm::step(double dt_s) {
  require_within("dt_s", dt_s, 0.0, kMaxDuration_s);
  Impl& m = *impl_;
  m.t_target_s += dt_s;
  const double tol = 1e-6 * m.h;
  while (static_cast<double>(m.tick + 1) * m.h <= m.t_target_s + tol) {
    m.physics_step();
    if (m.sink && static_cast<double>(m.tick) * m.h + tol >= m.next_snapshot_s) {
      m.sink(m.snapshot());
      m.next_snapshot_s += m.snapshot_period_s;
    }
  }
}

double SimArm::time_s() const { return static_cast<double>(impl_->tick) * impl_->h; }
ArmState SimArm::state() const { return impl_->snapshot(); }

void SimArm::set_snapshot_sink(SnapshotSink sink, double rate_hz) {
  require_within("rate_hz", rate_hz, 1e-3, impl_->cfg.physics_rate_hz);
  impl_->sink = std::move(sink);
  impl_->snapshot_period_s = 1.0 / rate_hz;
  impl_->next_snapshot_s = time_s() + impl_->snapshot_period_s;
}

const SimArmConfig& SimArm::config() const { return impl_->cfg; }
const Kinematics& SimArm::kinematics() const { return impl_->kin; }
double SimArm::physics_step_s() const { return impl_->h; }
Eigen::Vector4d SimArm::allowed_xy_m() const { return impl_->allowed; }

std::array<Eigen::Vector3d, kNumJoints> SimArm::bullet_link_com_m() const {
  std::array<Eigen::Vector3d, kNumJoints> out;
  for (int i = 0; i < kNumJoints; ++i)
    out[static_cast<std::size_t>(i)] = eig(impl_->body->localPosToWorld(i, btVector3(0, 0, 0)));
  return out;
}

Vector6d SimArm::bullet_motor_torques_nm() const {
  Vector6d tau;
  for (int i = 0; i < kNumJoints; ++i)
    tau[i] = impl_->motors[static_cast<std::size_t>(i)]->getAppliedImpulse(0) / impl_->h;
  return tau;
}

Eigen::Isometry3d SimArm::bullet_flange_pose() const {
  const Impl& m = *impl_;
  const int last = kNumJoints - 1;
  // Flange = last link's body frame composed with (body frame in link frame)^-1 and the tip offset.
  const Eigen::Isometry3d tip_in_body =
      m.link_frames[static_cast<std::size_t>(last)].com_in_link.inverse() * m.kin.model().tip_in_last_link;
  const btTransform w = m.body->getLink(last).m_cachedWorldTransform;
  Eigen::Isometry3d body_w = Eigen::Isometry3d::Identity();
  const btMatrix3x3& b = w.getBasis();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) body_w.linear()(r, c) = b[r][c];
  body_w.translation() = eig(w.getOrigin());
  return body_w * tip_in_body;
}

}  // namespace reach::sim
