// URDF -> ArmModel with liburdfdom, and the URDF lookup.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include <urdf_parser/urdf_parser.h>

#include "reach/core/errors.hpp"
#include "reach/sim/model.hpp"

#ifndef REACH_SIM_URDF_DIR
#define REACH_SIM_URDF_DIR ""
#endif

namespace reach::sim {
namespace {

Eigen::Isometry3d to_iso(const urdf::Pose& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z).normalized()
                   .toRotationMatrix();
  t.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return t;
}

LinkSpec to_link(const urdf::Link& l, const Eigen::Isometry3d& link_in_frame) {
  LinkSpec out;
  out.name = l.name;
  if (l.inertial) {
    const auto& in = *l.inertial;
    const Eigen::Isometry3d f = link_in_frame * to_iso(in.origin);
    Eigen::Matrix3d I;
    I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    out.mass_kg = in.mass;
    out.com_m = f.translation();
    out.inertia_kgm2 = f.linear() * I * f.linear().transpose();
  }
  for (const auto& c : l.collision_array) {
    if (!c || !c->geometry || c->geometry->type != urdf::Geometry::CYLINDER) continue;
    const auto& cyl = static_cast<const urdf::Cylinder&>(*c->geometry);
    out.collision.push_back({link_in_frame * to_iso(c->origin), cyl.radius, cyl.length});
  }
  return out;
}

bool has_mass(const urdf::Link& l) { return l.inertial && l.inertial->mass > 0.0; }

}  // namespace

std::string default_urdf_path() {
  if (const char* env = std::getenv("REACH_SIM_URDF"); env && *env) return env;
  namespace fs = std::filesystem;
  const fs::path source = fs::path(REACH_SIM_URDF_DIR) / "ur5.urdf";
  std::error_code ec;
  if (!source.empty() && fs::exists(source, ec)) return source.string();
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "reach" / "urdf" / "ur5.urdf";
    if (fs::exists(installed, ec)) return installed.string();
  }
  return source.string();
}

ArmModel load_arm_model(const std::string& urdf_path, const std::string& root_link, const std::string& tip_link) {
  std::ifstream in(urdf_path);
  if (!in) throw DataError("urdf_missing", "cannot open URDF '" + urdf_path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  const urdf::ModelInterfaceSharedPtr m = urdf::parseURDF(ss.str());
  if (!m) throw DataError("urdf_invalid", "URDF '" + urdf_path + "' does not parse");
  const urdf::LinkConstSharedPtr root = m->getLink(root_link);
  urdf::LinkConstSharedPtr link = m->getLink(tip_link);
  if (!root || !link)
    throw DataError("urdf_invalid", "URDF '" + urdf_path + "' has no link '" + (root ? tip_link : root_link) + "'");

  // Walk tip -> root, collecting the joints, then build the chain root -> tip.
  std::vector<urdf::LinkConstSharedPtr> path;
  for (; link && link != root; link = link->getParent()) path.push_back(link);
  if (link != root)
    throw DataError("urdf_invalid", "'" + tip_link + "' is not below '" + root_link + "' in " + urdf_path);

  ArmModel model;
  model.base = to_link(*root, Eigen::Isometry3d::Identity());
  int n = 0;
  Eigen::Isometry3d pending = Eigen::Isometry3d::Identity();  // fixed joints since the last revolute
  for (auto it = path.rbegin(); it != path.rend(); ++it) {
    const urdf::Link& l = **it;
    const urdf::Joint& j = *l.parent_joint;
    const Eigen::Isometry3d origin = to_iso(j.parent_to_joint_origin_transform);
    if (j.type == urdf::Joint::FIXED) {
      pending = pending * origin;
      if (has_mass(l))
        throw DataError("urdf_unsupported", "link '" + l.name + "' with mass on a fixed joint in " + urdf_path);
      continue;
    }
    if (j.type != urdf::Joint::REVOLUTE && j.type != urdf::Joint::CONTINUOUS)
      throw DataError("urdf_unsupported", "joint '" + j.name + "' is not revolute in " + urdf_path);
    if (n == kNumJoints)
      throw DataError("urdf_unsupported", "more than 6 revolute joints between '" + root_link + "' and '" +
                                              tip_link + "' in " + urdf_path);
    JointSpec& js = model.joints[n];
    js.name = j.name;
    js.origin = pending * origin;
    js.axis = Eigen::Vector3d(j.axis.x, j.axis.y, j.axis.z).normalized();
    if (j.type == urdf::Joint::REVOLUTE && j.limits) {
      js.lower_rad = j.limits->lower;
      js.upper_rad = j.limits->upper;
    } else {
      js.lower_rad = -2 * std::numbers::pi;
      js.upper_rad = 2 * std::numbers::pi;
    }
    js.max_speed_radps = j.limits && j.limits->velocity > 0 ? j.limits->velocity : kMaxJointSpeed_radps;
    js.max_effort_nm = j.limits ? j.limits->effort : 0.0;
    if (!(js.max_effort_nm > 0.0))
      throw DataError("urdf_invalid", "joint '" + j.name + "' has no effort limit in " + urdf_path);
    model.links[n] = to_link(l, Eigen::Isometry3d::Identity());
    pending = Eigen::Isometry3d::Identity();
    ++n;
  }
  if (n != kNumJoints)
    throw DataError("urdf_unsupported", "found " + std::to_string(n) + " revolute joints between '" + root_link +
                                            "' and '" + tip_link + "' in " + urdf_path + ", need 6");
  model.tip_in_last_link = pending;
  return model;
}

}  // namespace reach::sim
