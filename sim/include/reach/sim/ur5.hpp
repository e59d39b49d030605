#pragma once
// UR5 (CB3, "UR5 serie 3") constants: the DH table and the limits of the controller, with
// their units in the names (ur_rtde style). Source: the parameters of /work/shared/facts/ur5.md.
#include <array>
#include <numbers>

#include <Eigen/Geometry>

namespace reach::sim {

inline constexpr int kNumJoints = 6;
using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Standard (distal) DH, UR convention: A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
struct DhRow {
  double a_m, d_m, alpha_rad;
};
inline constexpr std::array<DhRow, kNumJoints> kUr5Dh{{
    {0.0, 0.089159, std::numbers::pi / 2},
    {-0.42500, 0.0, 0.0},
    {-0.39225, 0.0, 0.0},
    {0.0, 0.10915, std::numbers::pi / 2},
    {0.0, 0.09465, -std::numbers::pi / 2},
    {0.0, 0.0823, 0.0},
}};

// Flange (DH frame 6 = URDF tool0) pose in the UR Base frame from the DH chain.
Eigen::Isometry3d dh_flange_pose(const Vector6d& q_rad);

// Limits and controller defaults.
inline constexpr double kMaxJointSpeed_radps = std::numbers::pi;       // every joint
inline constexpr double kDefaultToolAccel_mps2 = 0.25;                 // ur_rtde speedL
inline constexpr double kDefaultStopAccel_mps2 = 10.0;                 // ur_rtde stopL
inline constexpr double kMinToolAccel_mps2 = 1e-3;
inline constexpr double kMaxToolAccel_mps2 = 20.0;
inline constexpr double kDefaultMaxToolSpeed_mps = 0.25;               // safety speed cap
inline constexpr double kMaxToolSpeedLimit_mps = 1.0;                  // highest cap accepted
inline constexpr double kDefaultWatchdog_s = 1.0;
inline constexpr double kMaxDuration_s = 3600.0;
inline constexpr double kDefaultPhysicsRate_hz = 500.0;
inline constexpr double kDefaultSnapshotRate_hz = 60.0;
inline constexpr double kDefaultPenLength_m = 0.15;
// Variable-damping DLS (damped least squares): no damping while sigma_min >= epsilon.
inline constexpr double kDefaultDlsEpsilon = 0.05;
inline constexpr double kDefaultDlsLambdaMax = 0.05;

}  // namespace reach::sim
