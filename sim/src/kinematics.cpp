// DH and URDF forward kinematics, the geometric Jacobian, gravity torques, DLS and IK.
#include <cmath>

#include <Eigen/Dense>

#include "reach/sim/model.hpp"

namespace reach::sim {

Eigen::Isometry3d dh_flange_pose(const Vector6d& q_rad) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int i = 0; i < kNumJoints; ++i) {
    const DhRow& r = kUr5Dh[static_cast<std::size_t>(i)];
    t = t * Eigen::AngleAxisd(q_rad[i], Eigen::Vector3d::UnitZ()) * Eigen::Translation3d(r.a_m, 0.0, r.d_m) *
        Eigen::AngleAxisd(r.alpha_rad, Eigen::Vector3d::UnitX());
  }
  return t;
}

Vector6d ur5_home_q_rad() {
  const double h = std::numbers::pi / 2;
  Vector6d q;
  q << 0.0, -h, h, -h, -h, 0.0;
  return q;
}

Kinematics::Kinematics(ArmModel model) : model_(std::move(model)) {}

void Kinematics::frames(const Vector6d& q_rad, ChainFrames& out) const {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int i = 0; i < kNumJoints; ++i) {
    const JointSpec& j = model_.joints[static_cast<std::size_t>(i)];
    t = t * j.origin;
    out.axis[static_cast<std::size_t>(i)] = t.linear() * j.axis;
    t = t * Eigen::AngleAxisd(q_rad[i], j.axis);
    out.link[static_cast<std::size_t>(i)] = t;
  }
  out.tip = t * model_.tip_in_last_link;
}

Eigen::Isometry3d Kinematics::tip_pose(const Vector6d& q_rad) const {
  ChainFrames f;
  frames(q_rad, f);
  return f.tip;
}

Matrix6d Kinematics::jacobian(const ChainFrames& f, const Eigen::Vector3d& point_m) {
  Matrix6d J;
  for (int i = 0; i < kNumJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    // A joint's origin lies on its axis; the child link frame origin is such a point.
    J.block<3, 1>(0, i) = f.axis[k].cross(point_m - f.link[k].translation());
    J.block<3, 1>(3, i) = f.axis[k];
  }
  return J;
}

Vector6d Kinematics::holding_torques(const ChainFrames& f, const Eigen::Vector3d& gravity_mps2) const {
  // tau_j = -sum_{i>=j} a_j . ((c_i - o_j) x m_i g)
  std::array<Eigen::Vector3d, kNumJoints> com;
  for (std::size_t i = 0; i < kNumJoints; ++i) com[i] = f.link[i] * model_.links[i].com_m;
  Vector6d tau;
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    Eigen::Vector3d moment = Eigen::Vector3d::Zero();
    const Eigen::Vector3d o = f.link[j].translation();
    for (std::size_t i = j; i < kNumJoints; ++i)
      moment += (com[i] - o).cross(model_.links[i].mass_kg * gravity_mps2);
    tau[static_cast<Eigen::Index>(j)] = -f.axis[j].dot(moment);
  }
  return tau;
}

Matrix6d Kinematics::mass_matrix(const ChainFrames& f) const {
  // M = sum over links k of m_k Jv_k^T Jv_k + Jw_k^T I_k Jw_k (COM Jacobians; joints i <= k move k).
  Matrix6d M = Matrix6d::Zero();
  for (int k = 0; k < kNumJoints; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    const LinkSpec& l = model_.links[uk];
    const Eigen::Matrix3d& R = f.link[uk].linear();
    const Eigen::Vector3d c = f.link[uk] * l.com_m;
    const Eigen::Matrix3d I = R * l.inertia_kgm2 * R.transpose();
    Eigen::Matrix<double, 3, kNumJoints> Jv, Iw;
    for (int i = 0; i <= k; ++i) {
      const auto ui = static_cast<std::size_t>(i);
      Jv.col(i) = f.axis[ui].cross(c - f.link[ui].translation());
      Iw.col(i) = I * f.axis[ui];
    }
    for (int i = 0; i <= k; ++i)
      for (int j = i; j <= k; ++j)
        M(i, j) += l.mass_kg * Jv.col(i).dot(Jv.col(j)) + f.axis[static_cast<std::size_t>(i)].dot(Iw.col(j));
  }
  M.triangularView<Eigen::StrictlyLower>() = M.transpose();
  return M;
}

double smallest_singular_value(const Matrix6d& J) {
  const Matrix6d JJt = J * J.transpose();
  Eigen::SelfAdjointEigenSolver<Matrix6d> es(JJt, Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(0.0, es.eigenvalues()[0]));
}

DlsResult dls_solve_given_sigma(const Matrix6d& J, const Vector6d& twist, double sigma_min, double epsilon,
                                double lambda_max) {
  DlsResult r;
  r.sigma_min = sigma_min;
  double lambda2 = 0.0;
  if (sigma_min < epsilon) {
    const double s = sigma_min / epsilon;
    lambda2 = (1.0 - s * s) * lambda_max * lambda_max;
  }
  r.lambda = std::sqrt(lambda2);
  const Matrix6d A = J * J.transpose() + lambda2 * Matrix6d::Identity();
  r.qd = J.transpose() * A.ldlt().solve(twist);
  return r;
}

DlsResult dls_solve(const Matrix6d& J, const Vector6d& twist, double epsilon, double lambda_max) {
  return dls_solve_given_sigma(J, twist, smallest_singular_value(J), epsilon, lambda_max);
}

namespace {
Eigen::Vector3d rotation_error(const Eigen::Matrix3d& target, const Eigen::Matrix3d& current) {
  const Eigen::AngleAxisd aa(target * current.transpose());
  return aa.axis() * aa.angle();
}
}  // namespace

std::optional<Vector6d> solve_ik(const Kinematics& kin, const Eigen::Isometry3d& target,
                                 const Eigen::Vector3d& tcp_in_tip_m, const Vector6d& q_seed, double tol_m,
                                 int max_iterations) {
  Vector6d q = q_seed;
  ChainFrames f;
  for (int it = 0; it < max_iterations; ++it) {
    kin.frames(q, f);
    const Eigen::Vector3d p = f.tip * tcp_in_tip_m;
    Vector6d e;
    e.head<3>() = target.translation() - p;
    e.tail<3>() = rotation_error(target.linear(), f.tip.linear());
    if (e.head<3>().norm() < tol_m && e.tail<3>().norm() < 1e-8) return q;
    // Limit the Cartesian step so Newton stays on the branch of the seed.
    const double n = e.head<3>().norm();
    if (n > 0.05) e.head<3>() *= 0.05 / n;
    const double a = e.tail<3>().norm();
    if (a > 0.2) e.tail<3>() *= 0.2 / a;
    const DlsResult d = dls_solve(Kinematics::jacobian(f, p), e, 1e-3, 1e-3);
    q += d.qd;
  }
  return std::nullopt;
}

}  // namespace reach::sim
