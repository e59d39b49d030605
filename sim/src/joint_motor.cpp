// The joint velocity motors of the simulated arm (see joint_motor.hpp).
#include "joint_motor.hpp"

#include <cmath>

#include <BulletDynamics/Featherstone/btMultiBodyConstraint.h>

namespace reach::sim::arm_detail {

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

JointVelocityMotor::JointVelocityMotor(btMultiBody* body, int link, btScalar max_impulse, const JointResponse* response)
    : btMultiBodyJointMotor(body, link, 0.0, max_impulse), response_(response) {
  m_bodyB = nullptr;
  m_linkB = -1;
}

void JointVelocityMotor::createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                                              const btContactSolverInfo& info) {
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

bool JointVelocityMotor::response_current() const {
  if (!response_ || m_bodyA->getNumDofs() != kNumJoints) return false;
  for (int i = 0; i < kNumJoints; ++i)
    if (response_->q_rad[i] != m_bodyA->getLink(i).m_jointPos[0]) return false;
  return true;
}

void JointVelocityMotor::fill_row(btMultiBodySolverConstraint& row, btMultiBodyJacobianData& data,
                                  btScalar desired_velocity) {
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

}  // namespace reach::sim::arm_detail
