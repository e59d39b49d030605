#pragma once
// The joint velocity motors of the simulated arm, and the joint-space inverse inertia their rows
// take their response from. Private to reach_sim.
#include <limits>

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>

#include "reach/sim/model.hpp"

namespace reach::sim::arm_detail {

// Inverse of a symmetric positive definite 6x6 matrix by Cholesky, A^-1 = L^-T L^-1 (fixed-size
// loops: Eigen's llt().solve(Identity) takes its dynamic-size path here and costs 3x as much).
Matrix6d spd_inverse(const Matrix6d& a);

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
  JointVelocityMotor(btMultiBody* body, int link, btScalar max_impulse, const JointResponse* response);
  int getIslandIdB() const override { return getIslandIdA(); }
  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override;

private:
  bool response_current() const;
  // What fillMultiBodyConstraint computes for a joint-space row on body A alone, with the
  // response taken from M^-1 instead of an articulated-body pass.
  void fill_row(btMultiBodySolverConstraint& row, btMultiBodyJacobianData& data, btScalar desired_velocity);

  const JointResponse* response_;
};

}  // namespace reach::sim::arm_detail
