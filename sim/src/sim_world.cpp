// The simulated arm's world: Bullet's btMultiBody built from the URDF model, its colliders,
// motors and joint limits, the whiteboard, and the arm's start pose above the board.
#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>

#include "bullet_convert.hpp"
#include "reach/core/errors.hpp"
#include "sim_arm_impl.hpp"

namespace reach::sim {
namespace arm_detail {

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

namespace {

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

}  // namespace
}  // namespace arm_detail

using arm_detail::bt;
using arm_detail::bt_quat;
using arm_detail::principal_frame;

SimArm::Impl::Impl(SimArmConfig c)
    : cfg(std::move(c)), kin(load_arm_model(cfg.urdf_path.empty() ? default_urdf_path() : cfg.urdf_path)) {
  h = 1.0 / cfg.physics_rate_hz;
  tcp_in_tip = Eigen::Vector3d(0.0, 0.0, cfg.pen_length_m);
  allowed << cfg.board.x_min_m - cfg.board_margin_m, cfg.board.x_max_m + cfg.board_margin_m,
      cfg.board.y_min_m - cfg.board_margin_m, cfg.board.y_max_m + cfg.board_margin_m;
  watchdog_ticks = static_cast<std::uint64_t>(std::llround(cfg.watchdog_s / h));
  build_world();
  place_at_start();
}

SimArm::Impl::~Impl() {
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

void SimArm::Impl::build_world() {
  make_world();
  add_arm_body();
  add_motors_and_limits();
  add_board();
}

// Bullet's default pools (4096 manifolds and algorithms, ~6.8 MiB) are sized for scenes of
// thousands of bodies; one arm over one board needs a few dozen pairs, and a server runs an arm
// per session, for days. A full pool falls back to the heap, so this bounds memory, not behaviour.
void SimArm::Impl::make_world() {
  btDefaultCollisionConstructionInfo pools;
  pools.m_defaultMaxPersistentManifoldPoolSize = 64;
  pools.m_defaultMaxCollisionAlgorithmPoolSize = 64;
  collision_config = std::make_unique<btDefaultCollisionConfiguration>(pools);
  dispatcher = std::make_unique<btCollisionDispatcher>(collision_config.get());
  broadphase = std::make_unique<btDbvtBroadphase>();
  solver = std::make_unique<btMultiBodyConstraintSolver>();
  world = std::make_unique<arm_detail::ArmWorld>(dispatcher.get(), broadphase.get(), solver.get(), collision_config.get());
  world->setGravity(btVector3(0, 0, -cfg.gravity_mps2));
  world->setForceUpdateAllAabbs(false);  // with the board asleep (add_board) only the arm's AABBs are updated
  world->getSolverInfo().m_numIterations = cfg.solver_iterations;
  world->getSolverInfo().m_timeStep = h;
  // Stop iterating once the constraint rows have converged (the default 0 always runs all
  // iterations); the motors converge in a few, which keeps one arm well above 200x real time.
  world->getSolverInfo().m_leastSquaresResidualThreshold = 1e-10;
}

// The arm as a btMultiBody of revolute joints, each link at its principal frame, with colliders.
void SimArm::Impl::add_arm_body() {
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
}

// A velocity motor on every joint, and its limit constraint (in the world only near a bound).
void SimArm::Impl::add_motors_and_limits() {
  const ArmModel& m = kin.model();
  for (int i = 0; i < kNumJoints; ++i) {
    const JointSpec& j = m.joints[static_cast<std::size_t>(i)];
    auto motor = std::make_unique<arm_detail::JointVelocityMotor>(body.get(), i, j.max_effort_nm * h, &response);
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
}

void SimArm::Impl::add_board() {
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

void SimArm::Impl::add_collider(int link, const LinkSpec& spec, const Eigen::Isometry3d& com_in_link, bool with_pen) {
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

void SimArm::Impl::place_at_start() {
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

}  // namespace reach::sim
