#include "pathformer/perception/robot_self_filter.h"

#include <algorithm>
#include <cmath>

namespace pathformer {

RobotSelfFilter::RobotSelfFilter(const LinkKinematics& kinematics, const Config& config)
    : kinematics_(kinematics), config_(config) {
  size_t n = 0;
  for (const LinkInfo& l : kinematics_.links()) n += l.shapes.size();
  shapes_.reserve(n);
  T_base_link_.reserve(kinematics_.links().size());
}

Status RobotSelfFilter::SetJoints(const Vector6d& q) {
  if (!q.allFinite()) return InvalidArgument("robot self-filter: joint state is not finite");
  kinematics_.ComputeLinkPoses(q, &T_base_link_);
  shapes_.clear();
  const float pad = static_cast<float>(std::max(config_.padding_m, 0.0));
  lo_ = Eigen::Vector3f::Constant(1e9f);
  hi_ = Eigen::Vector3f::Constant(-1e9f);
  const auto& links = kinematics_.links();
  int tool = -1;  // links are in depth-first order: the last one with shapes is the tool
  for (size_t i = 0; i < links.size(); ++i) {
    if (!links[i].shapes.empty()) tool = static_cast<int>(i);
  }
  for (size_t i = 0; i < links.size(); ++i) {
    if (config_.keep_tool && static_cast<int>(i) == tool) continue;
    for (const LinkShape& s : links[i].shapes) {
      const Eigen::Isometry3d T_base_shape = T_base_link_[i] * s.T_link_shape;
      Posed p;
      p.type = s.type;
      if (s.type == LinkShape::Type::kBox) {
        p.half = (0.5 * s.size_m).cast<float>() + Eigen::Vector3f::Constant(pad);
      } else if (s.type == LinkShape::Type::kCylinder) {
        p.half = Eigen::Vector3f(static_cast<float>(s.radius_m) + pad, static_cast<float>(s.radius_m) + pad,
                                 static_cast<float>(0.5 * s.length_m) + pad);
      } else {
        p.half = Eigen::Vector3f::Constant(static_cast<float>(s.radius_m) + pad);
      }
      const Eigen::Matrix3d R = T_base_shape.linear();
      p.R_shape_base = R.transpose().cast<float>();
      p.t_shape_base = (-R.transpose() * T_base_shape.translation()).cast<float>();
      // The shape's box in the base frame bounds it (for the quick reject).
      const Eigen::Vector3f c = T_base_shape.translation().cast<float>();
      const Eigen::Vector3f ext = R.cast<float>().cwiseAbs() * p.half;
      lo_ = lo_.cwiseMin(c - ext);
      hi_ = hi_.cwiseMax(c + ext);
      shapes_.push_back(p);
    }
  }
  posed_ = true;
  return Status::Ok();
}

bool RobotSelfFilter::Contains(const Eigen::Vector3f& p) const {
  if (!posed_ || (p.array() < lo_.array()).any() || (p.array() > hi_.array()).any()) return false;
  for (const Posed& s : shapes_) {
    const Eigen::Vector3f l = s.R_shape_base * p + s.t_shape_base;
    switch (s.type) {
      case LinkShape::Type::kBox:
        if ((l.cwiseAbs().array() <= s.half.array()).all()) return true;
        break;
      case LinkShape::Type::kCylinder:
        if (std::abs(l.z()) <= s.half.z() && l.x() * l.x() + l.y() * l.y() <= s.half.x() * s.half.x()) return true;
        break;
      case LinkShape::Type::kSphere:
        if (l.squaredNorm() <= s.half.x() * s.half.x()) return true;
        break;
    }
  }
  return false;
}

}  // namespace pathformer
