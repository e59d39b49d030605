#pragma once
// Conversions between Eigen and Bullet (double precision) values. Private to reach_sim.
#include <Eigen/Geometry>
#include <LinearMath/btMatrix3x3.h>
#include <LinearMath/btQuaternion.h>
#include <LinearMath/btTransform.h>
#include <LinearMath/btVector3.h>

namespace reach::sim::arm_detail {

inline btVector3 bt(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
inline Eigen::Vector3d eig(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
inline btMatrix3x3 bt(const Eigen::Matrix3d& r) {
  return {r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2)};
}
inline btQuaternion bt_quat(const Eigen::Matrix3d& r) {
  btQuaternion q;
  bt(r).getRotation(q);
  return q;
}
inline btTransform bt(const Eigen::Isometry3d& t) {
  return btTransform(bt(Eigen::Matrix3d(t.linear())), bt(Eigen::Vector3d(t.translation())));
}

}  // namespace reach::sim::arm_detail
