#include "pathformer/collision/collision_checker.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <exception>
#include <sstream>

#include <octomap/OcTree.h>

#include "collision_checker_internal.h"

#if !FCL_HAVE_OCTOMAP
#error "FCL was built without OctoMap support; CollisionChecker needs fcl::OcTree"
#endif

namespace pathformer {

namespace {

std::shared_ptr<fcl::CollisionGeometryd> MakeGeometry(const LinkShape& shape, double padding_m) {
  switch (shape.type) {
    case LinkShape::Type::kSphere:
      return std::make_shared<fcl::Sphered>(shape.radius_m + padding_m);
    case LinkShape::Type::kCylinder:
      return std::make_shared<fcl::Cylinderd>(shape.radius_m + padding_m, shape.length_m + 2.0 * padding_m);
    case LinkShape::Type::kBox:
    default: {
      const Eigen::Vector3d size = shape.size_m + Eigen::Vector3d::Constant(2.0 * padding_m);
      return std::make_shared<fcl::Boxd>(size.x(), size.y(), size.z());
    }
  }
}

}  // namespace

double collision_internal::LowestZ(const LinkShape& shape, const Eigen::Isometry3d& T_base_shape) {
  const double cz = T_base_shape.translation().z();
  const Eigen::Matrix3d& R = T_base_shape.linear();
  switch (shape.type) {
    case LinkShape::Type::kSphere:
      return cz - shape.radius_m;
    case LinkShape::Type::kCylinder: {
      const double az = std::clamp(R(2, 2), -1.0, 1.0);  // cylinder axis z component
      return cz - 0.5 * shape.length_m * std::abs(az) - shape.radius_m * std::sqrt(1.0 - az * az);
    }
    case LinkShape::Type::kBox:
    default:
      return cz - 0.5 * (std::abs(R(2, 0)) * shape.size_m.x() + std::abs(R(2, 1)) * shape.size_m.y() +
                         std::abs(R(2, 2)) * shape.size_m.z());
  }
}

void collision_internal::ReportInvalidInput(CollisionReport* report, const char* what) {
  if (report == nullptr) return;
  report->in_collision = true;
  report->kind = CollisionReport::Kind::kInvalidInput;
  report->other = what;
}

namespace {

bool AllFinite(const Vector6d& q) { return q.allFinite(); }

bool Contains(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

}  // namespace

std::string CollisionReport::ToString() const {
  if (!in_collision) return "no collision";
  std::ostringstream out;
  if (kind == Kind::kInvalidInput) {
    out << "invalid (non-finite) configuration";
    return out.str();
  }
  out << "link '" << link << "' hits " << (kind == Kind::kSelf ? "link '" + other + "'" : other);
  if (has_point) {
    out << " at (" << point_base_m.x() << ", " << point_base_m.y() << ", " << point_base_m.z() << ") m";
  }
  return out.str();
}

CollisionChecker::CollisionChecker() = default;
CollisionChecker::~CollisionChecker() = default;

Status CollisionChecker::Create(const Config& config, std::unique_ptr<CollisionChecker>* out) {
  const std::string path = config.urdf_path.empty() ? std::string(PATHFORMER_DEFAULT_URDF) : config.urdf_path;
  LinkKinematics kinematics;
  Status s = LinkKinematics::FromUrdfFile(path, &kinematics);
  if (!s.ok()) return s;
  return Create(kinematics, config, out);
}

Status CollisionChecker::Create(const LinkKinematics& kinematics, const Config& config,
                                std::unique_ptr<CollisionChecker>* out) {
  if (out == nullptr) return InvalidArgument("CollisionChecker: null output");
  if (!std::isfinite(config.table_height_m) || !std::isfinite(config.table_margin_m))
    return InvalidArgument("CollisionChecker: table height/margin must be finite");
  if (!(config.padding_m >= 0.0) || !(config.self_padding_m >= 0.0))
    return InvalidArgument("CollisionChecker: padding must be >= 0");
  if (!(config.max_joint_step_rad > 0.0) || !std::isfinite(config.max_joint_step_rad))
    return InvalidArgument("CollisionChecker: max_joint_step_rad must be > 0");
  if (config.min_joint_distance_self < 2) return InvalidArgument("CollisionChecker: min_joint_distance_self must be >= 2 (adjacent links always touch)");
  std::unique_ptr<CollisionChecker> checker(new CollisionChecker());
  checker->config_ = config;
  checker->kinematics_ = kinematics;
  try {
    Status s = checker->Build();
    if (!s.ok()) return s;
  } catch (const std::exception& e) {
    return Internal(std::string("CollisionChecker: FCL setup failed: ") + e.what());
  }
  *out = std::move(checker);
  return Status::Ok();
}

Status CollisionChecker::Build() {
  for (const auto* names : {&config_.check_links, &config_.ignore_links, &config_.table_exempt_links}) {
    for (const std::string& name : *names) {
      if (kinematics_.FindLink(name) < 0) return InvalidArgument("CollisionChecker: unknown link '" + name + "'");
    }
  }
  for (const auto& [a, b] : config_.self_disabled_pairs) {
    if (kinematics_.FindLink(a) < 0 || kinematics_.FindLink(b) < 0)
      return InvalidArgument("CollisionChecker: unknown link in self_disabled_pairs '" + a + "'/'" + b + "'");
  }
  for (int i = 0; i < kinematics_.num_links(); ++i) {
    const LinkInfo& link = kinematics_.links()[i];
    if (!config_.check_links.empty() && !Contains(config_.check_links, link.name)) continue;
    for (const LinkShape& shape : link.shapes) {
      ShapeSlot slot;
      slot.link = i;
      slot.shape = shape;
      bool is_static = true;  // no movable joint up to the root
      for (int l = i; l >= 0 && is_static; l = kinematics_.links()[l].parent) {
        is_static = kinematics_.links()[l].joint_index < 0;
      }
      slot.check_environment = !is_static && !Contains(config_.ignore_links, link.name);
      slot.check_table = !is_static && !Contains(config_.table_exempt_links, link.name);
      slot.env_object = std::make_unique<fcl::CollisionObjectd>(MakeGeometry(shape, config_.padding_m));
      slot.self_object = std::make_unique<fcl::CollisionObjectd>(MakeGeometry(shape, config_.self_padding_m));
      shapes_.push_back(std::move(slot));
      shape_links_.push_back(i);
      shape_geometry_.push_back(shape);
    }
  }
  if (shapes_.empty()) return InvalidArgument("CollisionChecker: no link with collision geometry to check");
  request_ = std::make_unique<fcl::CollisionRequestd>(1, false);
  result_ = std::make_unique<fcl::CollisionResultd>();
  T_base_link_.resize(kinematics_.num_links());

  if (config_.check_self_collision) {
    for (size_t a = 0; a < shapes_.size(); ++a) {
      for (size_t b = a + 1; b < shapes_.size(); ++b) {
        const int la = shapes_[a].link, lb = shapes_[b].link;
        if (kinematics_.JointDistance(la, lb) < config_.min_joint_distance_self) continue;
        const std::string& na = kinematics_.links()[la].name;
        const std::string& nb = kinematics_.links()[lb].name;
        const bool disabled = std::any_of(
            config_.self_disabled_pairs.begin(), config_.self_disabled_pairs.end(),
            [&](const auto& p) { return (p.first == na && p.second == nb) || (p.first == nb && p.second == na); });
        if (disabled) continue;
        self_pairs_.emplace_back(static_cast<int>(a), static_cast<int>(b));
      }
    }
    if (config_.disable_self_pairs_touching_at_home) {
      UpdateShapePoses(Vector6d::Zero());
      std::vector<std::pair<int, int>> kept;
      for (const auto& [a, b] : self_pairs_) {
        result_->clear();
        if (fcl::collide(shapes_[a].self_object.get(), shapes_[b].self_object.get(), *request_, *result_) == 0) {
          kept.emplace_back(a, b);
        }
      }
      self_pairs_ = std::move(kept);
    }
  }
  return Status::Ok();
}

Status CollisionChecker::SetEnvironment(std::shared_ptr<const octomap::OcTree> tree,
                                        const Eigen::Isometry3d& T_base_map) {
  if (!T_base_map.matrix().allFinite()) return InvalidArgument("SetEnvironment: non-finite T_base_map");
  ++environment_version_;
  octree_object_.reset();
  tree_.reset();
  occ_sums_.reset();
  voxel_object_.reset();
  if (!tree || tree->size() == 0) return Status::Ok();
  try {
    auto geometry = std::make_shared<fcl::OcTreed>(tree);
    octree_object_ = std::make_unique<fcl::CollisionObjectd>(geometry, T_base_map);
    octree_object_->computeAABB();
  } catch (const std::exception& e) {
    octree_object_.reset();
    return Internal(std::string("SetEnvironment: FCL octree failed: ") + e.what());
  }
  tree_ = std::move(tree);
  T_map_base_ = T_base_map.inverse();
  if (config_.octree_broad_phase) {
    // Occupied leaves (the same test FCL applies: log-odds >= the tree's occupancy threshold),
    // each covering 2^(16 - depth) voxels per axis.
    const double res = tree_->getResolution();
    const float thres = tree_->getOccupancyThresLog();
    Eigen::Vector3i lo = Eigen::Vector3i::Constant(std::numeric_limits<int>::max());
    Eigen::Vector3i hi = Eigen::Vector3i::Constant(std::numeric_limits<int>::min());
    std::vector<std::pair<Eigen::Vector3i, int>> leaves;  // (min voxel index, size in voxels)
    const unsigned max_depth = tree_->getTreeDepth();
    for (auto it = tree_->begin_leafs(), end = tree_->end_leafs(); it != end; ++it) {
      if (it->getLogOdds() < thres) continue;
      const int size = 1 << (max_depth - it.getDepth());
      const octomap::OcTreeKey key = it.getIndexKey();  // the leaf's lowest-corner voxel key
      const Eigen::Vector3i v(static_cast<int>(key[0]) - 32768, static_cast<int>(key[1]) - 32768,
                              static_cast<int>(key[2]) - 32768);
      leaves.emplace_back(v, size);
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v + Eigen::Vector3i::Constant(size));
    }
    const Eigen::Vector3i n = hi - lo;
    const double cells = leaves.empty() ? 0.0 : static_cast<double>(n.x() + 1) * (n.y() + 1) * (n.z() + 1);
    if (!leaves.empty() && cells <= 64e6) {  // a table up to 256 MB; beyond that FCL alone
      auto t = std::make_unique<OccupancySums>();
      t->resolution_m = res;
      t->origin = lo;
      t->n = n;
      t->sums.assign(static_cast<std::size_t>(cells), 0);
      for (const auto& [v, size] : leaves) {
        const Eigen::Vector3i a = v - lo;
        for (int i = 0; i < size; ++i)
          for (int j = 0; j < size; ++j)
            for (int k = 0; k < size; ++k) t->sums[t->At(a.x() + i + 1, a.y() + j + 1, a.z() + k + 1)] = 1;
      }
      for (int i = 1; i <= n.x(); ++i)  // prefix sums along each axis in turn
        for (int j = 1; j <= n.y(); ++j)
          for (int k = 1; k <= n.z(); ++k) t->sums[t->At(i, j, k)] += t->sums[t->At(i, j, k - 1)];
      for (int i = 1; i <= n.x(); ++i)
        for (int k = 1; k <= n.z(); ++k)
          for (int j = 1; j <= n.y(); ++j) t->sums[t->At(i, j, k)] += t->sums[t->At(i, j - 1, k)];
      for (int j = 1; j <= n.y(); ++j)
        for (int k = 1; k <= n.z(); ++k)
          for (int i = 1; i <= n.x(); ++i) t->sums[t->At(i, j, k)] += t->sums[t->At(i - 1, j, k)];
      occ_sums_ = std::move(t);
      // One voxel cube, re-posed per query by the exact octree clearance (collision_clearance.cc).
      voxel_object_ = std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::Boxd>(res, res, res));
    }
  }
  return Status::Ok();
}

bool CollisionChecker::MayTouchOctree(const Eigen::Vector3d& lo_base, const Eigen::Vector3d& hi_base) const {
  if (!occ_sums_) return true;
  const OccupancySums& t = *occ_sums_;
  // The box in the map frame (a rotated T_base_map gives the AABB of the rotated box).
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner((c & 1) ? hi_base.x() : lo_base.x(), (c & 2) ? hi_base.y() : lo_base.y(),
                                 (c & 4) ? hi_base.z() : lo_base.z());
    const Eigen::Vector3d p = T_map_base_ * corner;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (!lo.allFinite() || !hi.allFinite()) return true;
  // Voxel index ranges touched (closed box: a face on a voxel boundary counts both voxels), in
  // grid coordinates, clipped to the grid.
  int a[3], b[3];
  for (int d = 0; d < 3; ++d) {
    const double ia = std::floor(lo[d] / t.resolution_m) - t.origin[d];
    const double ib = std::floor(hi[d] / t.resolution_m) - t.origin[d];
    if (ib < 0.0 || ia > t.n[d] - 1) return false;
    a[d] = static_cast<int>(std::max(ia, 0.0));
    b[d] = static_cast<int>(std::min(ib, static_cast<double>(t.n[d] - 1))) + 1;  // exclusive
  }
  const auto S = [&](int i, int j, int k) { return static_cast<std::int64_t>(t.sums[t.At(i, j, k)]); };
  const std::int64_t count = S(b[0], b[1], b[2]) - S(a[0], b[1], b[2]) - S(b[0], a[1], b[2]) - S(b[0], b[1], a[2]) +
                             S(a[0], a[1], b[2]) + S(a[0], b[1], a[2]) + S(b[0], a[1], a[2]) - S(a[0], a[1], a[2]);
  return count > 0;
}

bool CollisionChecker::SlicesMayTouchOctree(const ShapeSlot& slot, double inflate_m) const {
  // Slices of the padded primitive along its long axis. Each slice's box is the exact AABB of a
  // cylinder slice (a disc of radius r normal to the unit axis a spans r sqrt(1 - a_i^2) along
  // base axis i, swept along the slice's piece of the axis) or of a box slice, and the slices
  // together hold the primitive, so "no slice box touches an occupied voxel" is exact.
  constexpr int kSlices = 4;
  const double pad = config_.padding_m;
  const Eigen::Matrix3d& R = slot.T_base_shape.linear();
  const Eigen::Vector3d c = slot.T_base_shape.translation();
  Eigen::Vector3d axis, half_cross;
  double half_len = 0.0;
  switch (slot.shape.type) {
    case LinkShape::Type::kCylinder: {
      axis = R.col(2);
      half_len = 0.5 * slot.shape.length_m + pad;
      const double r = slot.shape.radius_m + pad;
      for (int i = 0; i < 3; ++i) half_cross[i] = r * std::sqrt(std::max(0.0, 1.0 - axis[i] * axis[i]));
      break;
    }
    case LinkShape::Type::kBox: {
      const Eigen::Vector3d half = 0.5 * slot.shape.size_m + Eigen::Vector3d::Constant(pad);
      int k = 0;
      half.maxCoeff(&k);
      axis = R.col(k);
      half_len = half[k];
      half_cross.setZero();
      for (int j = 0; j < 3; ++j) {
        if (j != k) half_cross += half[j] * R.col(j).cwiseAbs();
      }
      break;
    }
    case LinkShape::Type::kSphere:
    default: {  // its AABB is tight
      const Eigen::Vector3d r = Eigen::Vector3d::Constant(slot.shape.radius_m + pad + inflate_m);
      return MayTouchOctree(c - r, c + r);
    }
  }
  half_cross += Eigen::Vector3d::Constant(inflate_m);
  half_len += inflate_m;
  for (int i = 0; i < kSlices; ++i) {
    const Eigen::Vector3d a = c + (-half_len + 2.0 * half_len * i / kSlices) * axis;
    const Eigen::Vector3d b = c + (-half_len + 2.0 * half_len * (i + 1) / kSlices) * axis;
    if (MayTouchOctree(a.cwiseMin(b) - half_cross, a.cwiseMax(b) + half_cross)) return true;
  }
  return false;
}

Status CollisionChecker::AddBox(const std::string& name, const Eigen::Isometry3d& T_base_box,
                                const Eigen::Vector3d& size_m) {
  if (!T_base_box.matrix().allFinite() || !size_m.allFinite() || !(size_m.minCoeff() > 0.0))
    return InvalidArgument("AddBox '" + name + "': non-finite pose or non-positive size");
  BoxSlot slot;
  slot.name = name.empty() ? "box" : name;
  slot.object = std::make_unique<fcl::CollisionObjectd>(
      std::make_shared<fcl::Boxd>(size_m.x(), size_m.y(), size_m.z()), T_base_box);
  slot.object->computeAABB();
  boxes_.push_back(std::move(slot));
  ++environment_version_;
  return Status::Ok();
}

void CollisionChecker::ClearBoxes() {
  boxes_.clear();
  ++environment_version_;
}

void CollisionChecker::EnvironmentAabbs(const Vector6d& q, std::vector<Eigen::AlignedBox3d>* out) {
  UpdateShapePoses(q);
  std::size_t n = 0;
  for (const ShapeSlot& slot : shapes_) n += slot.check_environment ? 1 : 0;
  out->resize(n);
  n = 0;
  for (const ShapeSlot& slot : shapes_) {
    if (!slot.check_environment) continue;
    const fcl::AABBd& box = slot.env_object->getAABB();
    (*out)[n++] = Eigen::AlignedBox3d(box.min_, box.max_);
  }
}

bool CollisionChecker::EnvironmentMayTouch(const Eigen::Vector3d& lo_base, const Eigen::Vector3d& hi_base) const {
  if (octree_object_ && MayTouchOctree(lo_base, hi_base)) return true;
  for (const BoxSlot& box : boxes_) {
    const fcl::AABBd& b = box.object->getAABB();
    if ((lo_base.array() <= b.max_.array()).all() && (b.min_.array() <= hi_base.array()).all()) return true;
  }
  return false;
}

bool CollisionChecker::EnvironmentMayTouchAt(const Vector6d& q) {
  if (!AllFinite(q)) return true;
  UpdateShapePoses(q);
  for (const ShapeSlot& slot : shapes_) {
    if (!slot.check_environment) continue;
    const fcl::AABBd& box = slot.env_object->getAABB();
    if (!EnvironmentMayTouch(box.min_, box.max_)) continue;
    if (!boxes_.empty() || !octree_object_ || !config_.octree_slices || SlicesMayTouchOctree(slot)) return true;
  }
  return false;
}

bool CollisionChecker::InStaticCollision(const Vector6d& q) {
  if (!AllFinite(q)) return true;
  try {
    UpdateShapePoses(q);
    return CheckCurrent(nullptr, false);
  } catch (const std::exception&) {
    return true;
  }
}

std::vector<std::pair<std::string, std::string>> CollisionChecker::SelfCollisionPairs() const {
  std::vector<std::pair<std::string, std::string>> names;
  for (const auto& [a, b] : self_pairs_) {
    names.emplace_back(kinematics_.links()[shapes_[a].link].name, kinematics_.links()[shapes_[b].link].name);
  }
  return names;
}

void CollisionChecker::UpdateShapePoses(const Vector6d& q) {
  kinematics_.ComputeLinkPoses(q, &T_base_link_);
  for (ShapeSlot& slot : shapes_) {
    slot.T_base_shape = T_base_link_[slot.link] * slot.shape.T_link_shape;
    const fcl::Transform3d T(slot.T_base_shape.matrix());
    slot.env_object->setTransform(T);
    slot.env_object->computeAABB();
    slot.self_object->setTransform(T);
    slot.self_object->computeAABB();
  }
}

void CollisionChecker::FillContactPoint(const fcl::CollisionObjectd* a, const fcl::CollisionObjectd* b,
                                        CollisionReport* report) {
  // Only after a hit: rerun the pair with contact generation to locate it.
  fcl::CollisionRequestd request(1, true);
  fcl::CollisionResultd result;
  if (fcl::collide(a, b, request, result) > 0) {
    report->has_point = true;
    report->point_base_m = result.getContact(0).pos;
  }
}

bool CollisionChecker::CheckCurrent(CollisionReport* report, bool environment) {
  auto hit = [&](const ShapeSlot& slot, CollisionReport::Kind kind, const std::string& other,
                 const fcl::CollisionObjectd* a, const fcl::CollisionObjectd* b) {
    if (report != nullptr) {
      report->in_collision = true;
      report->kind = kind;
      report->link = kinematics_.links()[slot.link].name;
      report->other = other;
      report->has_point = false;
      if (a != nullptr && b != nullptr) {
        try {
          FillContactPoint(a, b, report);
        } catch (const std::exception&) {
          report->has_point = false;
        }
      }
    }
    return true;
  };

  // Cheapest first: table (closed form), self, boxes, octree.
  const double table_z = config_.table_height_m + config_.table_margin_m;
  for (const ShapeSlot& slot : shapes_) {
    if (slot.check_table && collision_internal::LowestZ(slot.shape, slot.T_base_shape) < table_z) {
      if (report != nullptr) {
        hit(slot, CollisionReport::Kind::kTable, "table", nullptr, nullptr);
        report->has_point = true;
        report->point_base_m = slot.T_base_shape.translation();
        report->point_base_m.z() = config_.table_height_m;
      }
      return true;
    }
  }
  for (const auto& [a, b] : self_pairs_) {
    result_->clear();
    if (fcl::collide(shapes_[a].self_object.get(), shapes_[b].self_object.get(), *request_, *result_) > 0) {
      return hit(shapes_[a], CollisionReport::Kind::kSelf, kinematics_.links()[shapes_[b].link].name,
                 shapes_[a].self_object.get(), shapes_[b].self_object.get());
    }
  }
  if (!environment) return false;
  for (const BoxSlot& box : boxes_) {
    for (const ShapeSlot& slot : shapes_) {
      if (!slot.check_environment) continue;
      result_->clear();
      if (fcl::collide(slot.env_object.get(), box.object.get(), *request_, *result_) > 0) {
        return hit(slot, CollisionReport::Kind::kBox, box.name, slot.env_object.get(), box.object.get());
      }
    }
  }
  if (octree_object_) {
    for (const ShapeSlot& slot : shapes_) {
      if (!slot.check_environment) continue;
      const fcl::AABBd& box = slot.env_object->getAABB();
      if (!MayTouchOctree(box.min_, box.max_)) continue;
      if (config_.octree_slices && !SlicesMayTouchOctree(slot)) continue;
      ++octree_narrow_phase_calls_;
      result_->clear();
      if (fcl::collide(slot.env_object.get(), octree_object_.get(), *request_, *result_) > 0) {
        return hit(slot, CollisionReport::Kind::kOctree, "octree", slot.env_object.get(), octree_object_.get());
      }
    }
  }
  return false;
}

bool CollisionChecker::InCollision(const Vector6d& q, CollisionReport* report) {
  if (report != nullptr) *report = CollisionReport();
  if (!AllFinite(q)) {
    collision_internal::ReportInvalidInput(report);
    return true;  // conservative: an undefined configuration is never "free"
  }
  try {
    UpdateShapePoses(q);
    return CheckCurrent(report);
  } catch (const std::exception& e) {
    collision_internal::ReportInvalidInput(report, e.what());
    return true;
  }
}

Status CollisionChecker::CheckPath(const std::vector<Vector6d>& q_waypoints, PathReport* report) {
  PathReport local;
  PathReport& r = report != nullptr ? *report : local;
  r = PathReport();
  if (q_waypoints.empty()) return InvalidArgument("CheckPath: empty path");
  for (size_t k = 0; k < q_waypoints.size(); ++k) {
    if (!AllFinite(q_waypoints[k])) return InvalidArgument("CheckPath: waypoint " + std::to_string(k) + " is not finite");
  }
  auto fail = [&](int segment, double fraction, const Vector6d& q) {
    r.collision_free = false;
    r.segment_index = segment;
    r.segment_fraction = fraction;
    r.q_collision = q;
    std::ostringstream msg;
    msg << "segment " << segment << " (waypoint " << segment << " -> " << segment + 1 << ", fraction "
        << fraction << "): " << r.collision.ToString();
    return CollisionError(msg.str());
  };

  ++r.num_configurations_checked;
  if (InCollision(q_waypoints[0], &r.collision)) return fail(0, 0.0, q_waypoints[0]);
  Vector6d q;
  for (size_t k = 0; k + 1 < q_waypoints.size(); ++k) {
    const Vector6d& q0 = q_waypoints[k];
    const Vector6d delta = q_waypoints[k + 1] - q0;
    const int steps = std::max(1, static_cast<int>(std::ceil(delta.cwiseAbs().maxCoeff() / config_.max_joint_step_rad)));
    // j = 0 is the previous segment's end (already checked); j = steps is waypoint k + 1.
    for (int j = 1; j <= steps; ++j) {
      const double fraction = static_cast<double>(j) / steps;
      q = j == steps ? q_waypoints[k + 1] : Vector6d(q0 + fraction * delta);
      ++r.num_configurations_checked;
      if (InCollision(q, &r.collision)) return fail(static_cast<int>(k), fraction, q);
    }
  }
  r.collision = CollisionReport();
  return Status::Ok();
}

Status CollisionChecker::CheckSampledPath(const std::vector<Vector6d>& q_samples, PathReport* report) {
  PathReport local;
  PathReport& r = report != nullptr ? *report : local;
  r = PathReport();
  if (q_samples.empty()) return InvalidArgument("CheckSampledPath: empty path");
  for (size_t k = 0; k < q_samples.size(); ++k) {
    if (!AllFinite(q_samples[k])) return InvalidArgument("CheckSampledPath: sample " + std::to_string(k) + " is not finite");
  }
  auto fail = [&](size_t sample, const Vector6d& q) {
    r.collision_free = false;
    r.segment_index = static_cast<int>(sample);
    r.segment_fraction = 0.0;
    r.q_collision = q;
    std::ostringstream msg;
    msg << "sample " << sample << ": " << r.collision.ToString();
    return CollisionError(msg.str());
  };
  auto check = [&](const Vector6d& q) {
    ++r.num_configurations_checked;
    return InCollision(q, &r.collision);
  };
  const double step = config_.max_joint_step_rad;
  if (check(q_samples[0])) return fail(0, q_samples[0]);
  size_t last = 0;  // index of the last checked sample
  for (size_t i = 1; i < q_samples.size(); ++i) {
    const bool final_sample = i + 1 == q_samples.size();
    if (!final_sample && (q_samples[i] - q_samples[last]).cwiseAbs().maxCoeff() <= step) continue;
    // q_samples[i] is too far from the last checked one (or is the end): check the sample before
    // it first, then bridge what is still wider than a step.
    if ((q_samples[i] - q_samples[last]).cwiseAbs().maxCoeff() > step && i - 1 > last) {
      if (check(q_samples[i - 1])) return fail(i - 1, q_samples[i - 1]);
      last = i - 1;
      if (!final_sample && (q_samples[i] - q_samples[last]).cwiseAbs().maxCoeff() <= step) continue;
    }
    const Vector6d q0 = q_samples[last];
    const Vector6d delta = q_samples[i] - q0;
    const int steps = std::max(1, static_cast<int>(std::ceil(delta.cwiseAbs().maxCoeff() / step)));
    for (int j = 1; j < steps; ++j) {
      const Vector6d q = q0 + (static_cast<double>(j) / steps) * delta;
      if (check(q)) return fail(last, q);
    }
    if (check(q_samples[i])) return fail(i, q_samples[i]);
    last = i;
  }
  r.collision = CollisionReport();
  return Status::Ok();
}

}  // namespace pathformer
