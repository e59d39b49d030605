#pragma once
// The arm model read from a URDF (liburdfdom), and its kinematics: forward kinematics, the
// geometric Jacobian, gravity torques, damped least squares and a numerical inverse.
// No urdfdom or Bullet type appears here.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "reach/sim/ur5.hpp"

namespace reach::sim {

// A cylinder collider: axis along the frame's z, centred on the frame origin.
struct Cylinder {
  Eigen::Isometry3d frame = Eigen::Isometry3d::Identity();  // in the link frame
  double radius_m = 0.0;
  double length_m = 0.0;
};

struct LinkSpec {
  std::string name;
  double mass_kg = 0.0;
  Eigen::Vector3d com_m = Eigen::Vector3d::Zero();                // in the link frame
  Eigen::Matrix3d inertia_kgm2 = Eigen::Matrix3d::Zero();         // about the COM, link axes
  std::vector<Cylinder> collision;
};

struct JointSpec {
  std::string name;
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // child frame at q = 0, parent frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();           // in the child frame
  double lower_rad = 0.0, upper_rad = 0.0, max_speed_radps = 0.0, max_effort_nm = 0.0;
};

// A serial 6-R chain from a root link (the UR Base frame) to a tip frame (the flange).
// Fixed joints between revolute ones are folded into the next joint's origin.
struct ArmModel {
  LinkSpec base;
  std::array<JointSpec, kNumJoints> joints;
  std::array<LinkSpec, kNumJoints> links;  // the child link of each joint
  Eigen::Isometry3d tip_in_last_link = Eigen::Isometry3d::Identity();
};

// The URDF shipped in sim/urdf (found next to the source tree or the installed binary).
std::string default_urdf_path();
// Throws reach::DataError when the file cannot be parsed or the chain is not 6 revolute joints.
ArmModel load_arm_model(const std::string& urdf_path, const std::string& root_link = "base_link_inertia",
                        const std::string& tip_link = "tool0");

// World frames of one configuration (world = the root link frame).
struct ChainFrames {
  std::array<Eigen::Isometry3d, kNumJoints> link;  // child link frames
  std::array<Eigen::Vector3d, kNumJoints> axis;    // joint axes (unit)
  Eigen::Isometry3d tip = Eigen::Isometry3d::Identity();
};

class Kinematics {
public:
  explicit Kinematics(ArmModel model);
  const ArmModel& model() const { return model_; }

  void frames(const Vector6d& q_rad, ChainFrames& out) const;
  Eigen::Isometry3d tip_pose(const Vector6d& q_rad) const;
  // Geometric Jacobian [v; w] = J qd of the point `point_m` rigidly attached to the last link.
  static Matrix6d jacobian(const ChainFrames& f, const Eigen::Vector3d& point_m);
  // Joint torques that hold the arm still against gravity g (world frame, m/s^2).
  Vector6d holding_torques(const ChainFrames& f, const Eigen::Vector3d& gravity_mps2) const;
  // Joint-space inertia matrix M(q) (kg m^2): kinetic energy = qd^T M qd / 2.
  Matrix6d mass_matrix(const ChainFrames& f) const;

private:
  ArmModel model_;
};

// Damped least squares with variable damping: lambda^2 = (1 - (s/eps)^2) lambda_max^2 when the
// smallest singular value s is below eps, else 0.  qd = J^T (J J^T + lambda^2 I)^-1 twist.
struct DlsResult {
  Vector6d qd = Vector6d::Zero();
  double sigma_min = 0.0;
  double lambda = 0.0;
};
DlsResult dls_solve(const Matrix6d& J, const Vector6d& twist, double epsilon, double lambda_max);
// The same with sigma_min already known (e.g. refreshed at a lower rate than the solve).
DlsResult dls_solve_given_sigma(const Matrix6d& J, const Vector6d& twist, double sigma_min, double epsilon,
                                double lambda_max);
double smallest_singular_value(const Matrix6d& J);

// Numerical inverse kinematics of the point tcp_in_tip (in the tip frame) to the pose
// `target` (world), Newton steps from q_seed; empty when it does not converge to tol_m / 1e-8 rad.
std::optional<Vector6d> solve_ik(const Kinematics& kin, const Eigen::Isometry3d& target,
                                 const Eigen::Vector3d& tcp_in_tip_m, const Vector6d& q_seed,
                                 double tol_m = 1e-9, int max_iterations = 200);

// The UR home pose with the tool pointing down: [0, -90, 90, -90, -90, 0] deg.
Vector6d ur5_home_q_rad();

}  // namespace reach::sim
