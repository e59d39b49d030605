// The UR5 model read from the URDF against the DH table, the Jacobian against finite
// differences, gravity torques, DLS and the inverse kinematics over the board.
#include <random>

#include <gtest/gtest.h>

#include "reach/core/errors.hpp"
#include "reach/sim/board.hpp"
#include "reach/sim/model.hpp"

namespace rs = reach::sim;

namespace {
const rs::Kinematics& kin() {
  static const rs::Kinematics k(rs::load_arm_model(rs::default_urdf_path()));
  return k;
}
rs::Vector6d random_q(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-std::numbers::pi, std::numbers::pi);
  rs::Vector6d q;
  for (int i = 0; i < 6; ++i) q[i] = u(rng);
  return q;
}
Eigen::Isometry3d tool_down_at(double x, double y, double z) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}
}  // namespace

TEST(SimModel, Urdf_ParsesSixRevoluteJointsWithFactSheetLimitsAndMasses) {
  const rs::ArmModel& m = kin().model();
  EXPECT_EQ(m.joints[0].name, "shoulder_pan_joint");
  EXPECT_EQ(m.joints[5].name, "wrist_3_joint");
  EXPECT_DOUBLE_EQ(m.joints[2].upper_rad, std::numbers::pi);  // elbow halved to +-pi
  EXPECT_DOUBLE_EQ(m.joints[0].upper_rad, 2 * std::numbers::pi);
  EXPECT_DOUBLE_EQ(m.joints[1].max_effort_nm, 150.0);
  EXPECT_DOUBLE_EQ(m.joints[4].max_effort_nm, 28.0);
  for (const auto& j : m.joints) EXPECT_DOUBLE_EQ(j.max_speed_radps, std::numbers::pi);
  double mass = 0;
  for (const auto& l : m.links) mass += l.mass_kg;
  EXPECT_NEAR(mass, 3.7 + 8.393 + 2.33 + 1.219 + 1.219 + 0.1879, 1e-12);
  EXPECT_DOUBLE_EQ(m.base.mass_kg, 4.0);
  // Upper arm: the cylinder tensor rotated by pitch pi/2 is diag(izz, iyy, ixx) in the link frame.
  EXPECT_NEAR(m.links[1].inertia_kgm2(0, 0), 0.0151074, 1e-9);
  EXPECT_NEAR(m.links[1].inertia_kgm2(2, 2), 0.1338858354, 1e-9);
  for (const auto& l : m.links) EXPECT_FALSE(l.collision.empty()) << l.name;
}

TEST(SimModel, MissingUrdf_IsADataErrorNamingThePath) {
  try {
    rs::load_arm_model("/nonexistent/ur5.urdf");
    FAIL();
  } catch (const reach::DataError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/ur5.urdf"), std::string::npos);
  }
}

TEST(SimKinematics, UrdfForwardKinematics_AgreesWithDhChainWithin1um) {
  std::mt19937 rng(5);
  double worst_m = 0, worst_rot = 0;
  for (int n = 0; n < 2000; ++n) {
    const rs::Vector6d q = random_q(rng);
    const Eigen::Isometry3d a = kin().tip_pose(q), b = rs::dh_flange_pose(q);
    worst_m = std::max(worst_m, (a.translation() - b.translation()).norm());
    worst_rot = std::max(worst_rot, (a.linear() - b.linear()).cwiseAbs().maxCoeff());
  }
  RecordProperty("fk_max_error_m", std::to_string(worst_m));
  std::printf("URDF vs DH FK: max position error %.3g m, max rotation-matrix error %.3g\n", worst_m, worst_rot);
  EXPECT_LT(worst_m, 1e-6);
  EXPECT_LT(worst_rot, 1e-6);
}

TEST(SimKinematics, ZeroAndHomePoses_MatchTheFactSheet) {
  const Eigen::Vector3d zero = kin().tip_pose(rs::Vector6d::Zero()).translation();
  EXPECT_NEAR((zero - Eigen::Vector3d(-0.81725, -0.19145, -0.00549)).norm(), 0, 2e-5);
  const Eigen::Isometry3d home = kin().tip_pose(rs::ur5_home_q_rad());
  EXPECT_NEAR((home.translation() - Eigen::Vector3d(-0.4869, -0.1091, 0.4319)).norm(), 0, 2e-4);
  EXPECT_NEAR(home.linear()(2, 2), -1.0, 1e-9);  // tool z straight down
}

TEST(SimKinematics, GeometricJacobian_AgreesWithFiniteDifferences) {
  std::mt19937 rng(7);
  const Eigen::Vector3d pen(0, 0, 0.15);
  double worst = 0;
  for (int n = 0; n < 200; ++n) {
    const rs::Vector6d q = random_q(rng);
    rs::ChainFrames f;
    kin().frames(q, f);
    const rs::Matrix6d J = rs::Kinematics::jacobian(f, f.tip * pen);
    const double e = 1e-6;
    for (int i = 0; i < 6; ++i) {
      rs::Vector6d qp = q, qm = q;
      qp[i] += e;
      qm[i] -= e;
      const Eigen::Isometry3d tp = kin().tip_pose(qp), tm = kin().tip_pose(qm);
      const Eigen::Vector3d dv = ((tp * pen) - (tm * pen)) / (2 * e);
      const Eigen::Matrix3d dR = (tp.linear() - tm.linear()) / (2 * e) * kin().tip_pose(q).linear().transpose();
      const Eigen::Vector3d dw(dR(2, 1), dR(0, 2), dR(1, 0));  // vee of the skew matrix
      worst = std::max(worst, (dv - J.block<3, 1>(0, i)).cwiseAbs().maxCoeff());
      worst = std::max(worst, (dw - J.block<3, 1>(3, i)).cwiseAbs().maxCoeff());
    }
  }
  std::printf("geometric Jacobian vs central differences: max error %.3g\n", worst);
  EXPECT_LT(worst, 1e-7);
}

TEST(SimKinematics, JacobianDeterminant_FollowsTheUr5Factorisation) {
  std::mt19937 rng(11);
  for (int n = 0; n < 200; ++n) {
    const rs::Vector6d q = random_q(rng);
    rs::ChainFrames f;
    kin().frames(q, f);
    const double det = rs::Kinematics::jacobian(f, f.tip.translation()).determinant();
    const double a2 = -0.425, a3 = -0.39225, d5 = 0.09465;
    const double expect = std::sin(q[2]) * std::sin(q[4]) * a2 * a3 *
                          (a2 * std::cos(q[1]) + a3 * std::cos(q[1] + q[2]) + d5 * std::sin(q[1] + q[2] + q[3]));
    EXPECT_NEAR(std::abs(det), std::abs(expect), 1e-9);
  }
}

TEST(SimKinematics, HoldingTorques_MatchTheFactSheetFigures) {
  rs::Vector6d q;
  q << 0.3, -1.2, 1.4, -1.8, -1.571, 0.5;
  rs::ChainFrames f;
  kin().frames(q, f);
  const rs::Vector6d tau = kin().holding_torques(f, Eigen::Vector3d(0, 0, -9.81));
  EXPECT_NEAR(std::abs(tau[1]), 30.7, 0.1);
  EXPECT_NEAR(std::abs(tau[2]), 16.8, 0.1);
  EXPECT_NEAR(tau[0], 0.0, 1e-9);  // the pan axis is vertical
}

TEST(SimDls, WellConditioned_IsTheExactInverseWithoutDamping) {
  rs::ChainFrames f;
  kin().frames(rs::ur5_home_q_rad(), f);
  const rs::Matrix6d J = rs::Kinematics::jacobian(f, f.tip.translation());
  rs::Vector6d twist;
  twist << 0.02, -0.01, 0.0, 0.0, 0.0, 0.1;
  const rs::DlsResult d = rs::dls_solve(J, twist, 0.05, 0.05);
  EXPECT_EQ(d.lambda, 0.0);
  EXPECT_LT((J * d.qd - twist).norm(), 1e-12);
}

TEST(SimDls, AtTheStretchedElbow_DampingKeepsJointSpeedsBounded) {
  rs::Vector6d q = rs::ur5_home_q_rad();
  q[2] = 1e-4;  // elbow almost straight: sigma_min -> 0
  rs::ChainFrames f;
  kin().frames(q, f);
  const rs::Matrix6d J = rs::Kinematics::jacobian(f, f.tip.translation());
  const Eigen::JacobiSVD<rs::Matrix6d> svd(J, Eigen::ComputeFullU);
  const rs::Vector6d toward = svd.matrixU().col(5) * 0.1;  // along the singular direction
  const rs::DlsResult d = rs::dls_solve(J, toward, 0.05, 0.05);
  EXPECT_LT(d.sigma_min, 0.05);
  EXPECT_GT(d.lambda, 0.04);
  EXPECT_LT(d.qd.norm(), 0.1 / (2 * 0.04));  // bounded by |x|/(2 lambda)
}

TEST(SimIk, EveryCornerAndTheCentreOfTheBoard_AreReachablePointingDown) {
  const rs::Board b;
  const Eigen::Vector3d pen(0, 0, 0.15);
  const std::vector<Eigen::Vector2d> pts = {b.centre_m(),
                                            {b.x_min_m, b.y_min_m},
                                            {b.x_min_m, b.y_max_m},
                                            {b.x_max_m, b.y_min_m},
                                            {b.x_max_m, b.y_max_m}};
  for (const Eigen::Vector2d& p : pts) {
    const auto q = rs::solve_ik(kin(), tool_down_at(p.x(), p.y(), b.surface_z_m), pen, rs::ur5_home_q_rad());
    ASSERT_TRUE(q.has_value()) << p.transpose();
    const Eigen::Isometry3d t = kin().tip_pose(*q);
    EXPECT_LT(((t * pen) - Eigen::Vector3d(p.x(), p.y(), b.surface_z_m)).norm(), 1e-8);
    EXPECT_NEAR(std::remainder((*q)[4] + std::numbers::pi / 2, 2 * std::numbers::pi), 0.0, 1e-6)
        << "inboard-wrist branch (q5 = -90 deg)";
    for (int i = 0; i < 6; ++i) {
      EXPECT_GE((*q)[i], kin().model().joints[static_cast<std::size_t>(i)].lower_rad);
      EXPECT_LE((*q)[i], kin().model().joints[static_cast<std::size_t>(i)].upper_rad);
    }
    rs::ChainFrames f;
    kin().frames(*q, f);
    const rs::DlsResult d = rs::dls_solve(rs::Kinematics::jacobian(f, f.tip * pen), rs::Vector6d::Zero(), 0.05, 0.05);
    EXPECT_GT(d.sigma_min, 0.05) << "far from singularities at " << p.transpose();
  }
}

// M(q) from the COM Jacobians, checked against the kinetic energy of the links computed from
// forward kinematics alone: COM velocities and angular velocities by central differences
// along a random joint velocity, T = Σ ½ m v² + ½ ωᵀ I_world ω = ½ q̇ᵀ M q̇.
TEST(SimKinematics, MassMatrix_GivesTheLinksKineticEnergyAndIsPositiveDefinite) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const rs::ArmModel& m = kin().model();
  double worst = 0;
  for (int n = 0; n < 100; ++n) {
    const rs::Vector6d q = random_q(rng);
    rs::Vector6d qd;
    for (int i = 0; i < 6; ++i) qd[i] = u(rng);
    rs::ChainFrames f, fp, fm;
    kin().frames(q, f);
    const double e = 1e-6;
    kin().frames(q + e * qd, fp);
    kin().frames(q - e * qd, fm);
    double energy = 0;
    for (std::size_t k = 0; k < 6; ++k) {
      const rs::LinkSpec& l = m.links[k];
      const Eigen::Vector3d v = (fp.link[k] * l.com_m - fm.link[k] * l.com_m) / (2 * e);
      const Eigen::Matrix3d dR = (fp.link[k].linear() - fm.link[k].linear()) / (2 * e) * f.link[k].linear().transpose();
      const Eigen::Vector3d w(dR(2, 1), dR(0, 2), dR(1, 0));
      const Eigen::Matrix3d inertia = f.link[k].linear() * l.inertia_kgm2 * f.link[k].linear().transpose();
      energy += 0.5 * l.mass_kg * v.squaredNorm() + 0.5 * w.dot(inertia * w);
    }
    const rs::Matrix6d M = kin().mass_matrix(f);
    worst = std::max(worst, std::abs(0.5 * qd.dot(M * qd) - energy) / energy);
    EXPECT_LT((M - M.transpose()).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_EQ(Eigen::LLT<rs::Matrix6d>(M).info(), Eigen::Success);
  }
  std::printf("mass matrix vs kinetic energy from finite differences: max relative error %.3g\n", worst);
  EXPECT_LT(worst, 1e-7);
}
