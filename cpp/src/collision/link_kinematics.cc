#include "pathformer/collision/link_kinematics.h"

#include <cmath>
#include <exception>
#include <fstream>
#include <limits>
#include <sstream>
#include <utility>

#include <urdf_parser/urdf_parser.h>

namespace pathformer {
namespace {

Eigen::Isometry3d ToIsometry(const urdf::Pose& pose) {
  double qx, qy, qz, qw;
  pose.rotation.getQuaternion(qx, qy, qz, qw);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  return T;
}

Status ConvertShape(const std::string& link_name, const urdf::Collision& collision,
                    LinkShape* shape) {
  if (!collision.geometry) return InvalidArgument("link '" + link_name + "': collision without geometry");
  shape->T_link_shape = ToIsometry(collision.origin);
  const urdf::Geometry& g = *collision.geometry;
  switch (g.type) {
    case urdf::Geometry::SPHERE: {
      const auto& s = static_cast<const urdf::Sphere&>(g);
      shape->type = LinkShape::Type::kSphere;
      shape->radius_m = s.radius;
      if (!(s.radius > 0.0)) return InvalidArgument("link '" + link_name + "': sphere radius <= 0");
      return Status::Ok();
    }
    case urdf::Geometry::CYLINDER: {
      const auto& c = static_cast<const urdf::Cylinder&>(g);
      shape->type = LinkShape::Type::kCylinder;
      shape->radius_m = c.radius;
      shape->length_m = c.length;
      if (!(c.radius > 0.0) || !(c.length > 0.0))
        return InvalidArgument("link '" + link_name + "': cylinder radius/length <= 0");
      return Status::Ok();
    }
    case urdf::Geometry::BOX: {
      const auto& b = static_cast<const urdf::Box&>(g);
      shape->type = LinkShape::Type::kBox;
      shape->size_m = Eigen::Vector3d(b.dim.x, b.dim.y, b.dim.z);
      if (!(shape->size_m.minCoeff() > 0.0)) return InvalidArgument("link '" + link_name + "': box size <= 0");
      return Status::Ok();
    }
    default:
      return InvalidArgument("link '" + link_name +
                             "': only sphere/cylinder/box collision geometry is supported");
  }
}

}  // namespace

Status LinkKinematics::FromUrdfFile(const std::string& urdf_path, LinkKinematics* out) {
  std::ifstream in(urdf_path);
  if (!in) return NotFound("cannot open URDF '" + urdf_path + "'");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return FromUrdfString(buffer.str(), out);
}

Status LinkKinematics::FromUrdfString(const std::string& urdf_xml, LinkKinematics* out) {
  if (out == nullptr) return InvalidArgument("LinkKinematics: null output");
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(urdf_xml);
  } catch (const std::exception& e) {
    return InvalidArgument(std::string("URDF parse error: ") + e.what());
  }
  if (!model || !model->getRoot()) return InvalidArgument("URDF parse failed (malformed XML or no root link)");

  LinkKinematics result;
  std::vector<double> lower, upper, velocity;
  // Depth-first walk: explicit stack of (link, parent index); children pushed in reverse so the
  // first child is visited first, which keeps the serial chain's joints in URDF order.
  std::vector<std::pair<urdf::LinkConstSharedPtr, int>> stack{{model->getRoot(), -1}};
  while (!stack.empty()) {
    auto [link, parent] = stack.back();
    stack.pop_back();
    LinkInfo info;
    info.name = link->name;
    info.parent = parent;
    if (parent >= 0) {
      const urdf::JointConstSharedPtr joint = link->parent_joint;
      if (!joint) return InvalidArgument("link '" + link->name + "' has no parent joint");
      info.joint_name = joint->name;
      info.T_parent_joint = ToIsometry(joint->parent_to_joint_origin_transform);
      const Eigen::Vector3d axis(joint->axis.x, joint->axis.y, joint->axis.z);
      switch (joint->type) {
        case urdf::Joint::FIXED:
          info.joint_type = LinkInfo::JointType::kFixed;
          break;
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS:
        case urdf::Joint::PRISMATIC: {
          if (!(axis.norm() > 1e-9)) return InvalidArgument("joint '" + joint->name + "': zero axis");
          info.axis = axis.normalized();
          info.joint_type = joint->type == urdf::Joint::PRISMATIC ? LinkInfo::JointType::kPrismatic
                                                                  : LinkInfo::JointType::kRevolute;
          info.joint_index = static_cast<int>(result.joint_names_.size());
          result.joint_names_.push_back(joint->name);
          const bool bounded = joint->type != urdf::Joint::CONTINUOUS && joint->limits;
          const double inf = std::numeric_limits<double>::infinity();
          lower.push_back(bounded ? joint->limits->lower : -inf);
          upper.push_back(bounded ? joint->limits->upper : inf);
          velocity.push_back(joint->limits && joint->limits->velocity > 0.0 ? joint->limits->velocity : inf);
          break;
        }
        default:
          return InvalidArgument("joint '" + joint->name + "': floating/planar joints are not supported");
      }
    }
    for (const auto& collision : link->collision_array) {
      if (!collision) continue;
      LinkShape shape;
      Status s = ConvertShape(link->name, *collision, &shape);
      if (!s.ok()) return s;
      info.shapes.push_back(shape);
    }
    // urdfdom keeps collision_array empty and only sets `collision` when there is a single one.
    if (info.shapes.empty() && link->collision) {
      LinkShape shape;
      Status s = ConvertShape(link->name, *link->collision, &shape);
      if (!s.ok()) return s;
      info.shapes.push_back(shape);
    }
    const int index = static_cast<int>(result.links_.size());
    result.links_.push_back(std::move(info));
    for (auto it = link->child_links.rbegin(); it != link->child_links.rend(); ++it) {
      stack.emplace_back(*it, index);
    }
  }
  if (static_cast<int>(result.joint_names_.size()) != kNumJoints) {
    return InvalidArgument("URDF has " + std::to_string(result.joint_names_.size()) +
                           " movable joints, expected " + std::to_string(kNumJoints));
  }
  for (int i = 0; i < kNumJoints; ++i) {
    result.lower_rad_[i] = lower[i];
    result.upper_rad_[i] = upper[i];
    result.max_velocity_rad_s_[i] = velocity[i];
    if (!(lower[i] <= upper[i])) return InvalidArgument("joint '" + result.joint_names_[i] + "': lower > upper");
  }
  *out = std::move(result);
  return Status::Ok();
}

int LinkKinematics::FindLink(const std::string& name) const {
  for (int i = 0; i < num_links(); ++i) {
    if (links_[i].name == name) return i;
  }
  return -1;
}

void LinkKinematics::ComputeLinkPoses(const Vector6d& q,
                                      std::vector<Eigen::Isometry3d>* T_base_link) const {
  T_base_link->resize(links_.size());
  for (size_t i = 0; i < links_.size(); ++i) {
    const LinkInfo& link = links_[i];
    if (link.parent < 0) {
      (*T_base_link)[i].setIdentity();
      continue;
    }
    Eigen::Isometry3d T_joint_child = Eigen::Isometry3d::Identity();
    if (link.joint_type == LinkInfo::JointType::kRevolute) {
      T_joint_child.linear() = Eigen::AngleAxisd(q[link.joint_index], link.axis).toRotationMatrix();
    } else if (link.joint_type == LinkInfo::JointType::kPrismatic) {
      T_joint_child.translation() = q[link.joint_index] * link.axis;
    }
    // Parents precede children in links_, so the parent's pose is already final.
    (*T_base_link)[i] = (*T_base_link)[link.parent] * link.T_parent_joint * T_joint_child;
  }
}

bool LinkKinematics::Adjacent(int a, int b) const {
  if (a < 0 || b < 0 || a >= num_links() || b >= num_links()) return false;
  return links_[a].parent == b || links_[b].parent == a;
}

int LinkKinematics::JointDistance(int a, int b) const {
  if (a < 0 || b < 0 || a >= num_links() || b >= num_links()) return -1;
  auto depth = [this](int i) {
    int d = 0;
    for (; links_[i].parent >= 0; i = links_[i].parent) ++d;
    return d;
  };
  int da = depth(a), db = depth(b), dist = 0;
  while (da > db) { a = links_[a].parent; --da; ++dist; }
  while (db > da) { b = links_[b].parent; --db; ++dist; }
  while (a != b) { a = links_[a].parent; b = links_[b].parent; dist += 2; }
  return dist;
}

}  // namespace pathformer
