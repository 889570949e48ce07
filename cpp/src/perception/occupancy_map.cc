#include "pathformer/perception/occupancy_map.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <string>

namespace pathformer {
namespace {

bool IsProbability(double p) { return std::isfinite(p) && p > 0.0 && p < 1.0; }

}  // namespace

DepthToPoints::Config OccupancyMap::DepthConfig(const Config& c) {
  DepthToPoints::Config d;
  d.min_range_m = c.min_range_m;
  d.max_range_m = c.max_range_m;
  d.stride = c.stride;
  d.free_rays_beyond_range = c.free_rays_beyond_range;
  d.no_return_is_free = c.no_return_is_free;
  return d;
}

Status OccupancyMap::ValidateConfig(const Config& c) {
  if (!std::isfinite(c.resolution_m) || c.resolution_m < 1e-3 || c.resolution_m > 1.0) {
    return InvalidArgument("OccupancyMap: resolution_m must be in [0.001, 1], got " +
                           std::to_string(c.resolution_m));
  }
  if (!c.map_origin_base_m.allFinite()) {
    return InvalidArgument("OccupancyMap: map_origin_base_m must be finite");
  }
  if (Status s = DepthToPoints::ValidateConfig(DepthConfig(c)); !s.ok()) return s;
  if (!IsProbability(c.prob_hit) || c.prob_hit <= 0.5) {
    return InvalidArgument("OccupancyMap: prob_hit must be in (0.5, 1)");
  }
  if (!IsProbability(c.prob_miss) || c.prob_miss >= 0.5) {
    return InvalidArgument("OccupancyMap: prob_miss must be in (0, 0.5)");
  }
  if (!IsProbability(c.clamping_thres_min) || !IsProbability(c.clamping_thres_max) ||
      !IsProbability(c.occupancy_thres) || !(c.clamping_thres_min < c.occupancy_thres) ||
      !(c.occupancy_thres < c.clamping_thres_max)) {
    return InvalidArgument(
        "OccupancyMap: need 0 < clamping_thres_min < occupancy_thres < clamping_thres_max < 1");
  }
  if (!std::isfinite(c.table_z_m) || !std::isfinite(c.table_margin_m) || c.table_margin_m < 0.0) {
    return InvalidArgument("OccupancyMap: table_z_m must be finite and table_margin_m >= 0");
  }
  return Status::Ok();
}

Status OccupancyMap::Create(const Config& config, std::unique_ptr<OccupancyMap>* out) {
  if (out == nullptr) return InvalidArgument("OccupancyMap::Create: null output");
  if (Status s = ValidateConfig(config); !s.ok()) return s;
  try {
    out->reset(new OccupancyMap(config));
  } catch (const std::exception& e) {
    return Internal(std::string("OccupancyMap::Create: ") + e.what());
  }
  return Status::Ok();
}

OccupancyMap::OccupancyMap(const Config& config)
    : config_(config),
      tree_(std::make_shared<octomap::OcTree>(config.resolution_m)),
      rays_(tree_->getResolution()),
      depth_to_points_(DepthConfig(config)),
      hit_keys_(1 << 14),
      free_target_keys_(1 << 14),
      free_keys_(1 << 17) {
  tree_->setProbHit(config.prob_hit);
  tree_->setProbMiss(config.prob_miss);
  tree_->setClampingThresMin(config.clamping_thres_min);
  tree_->setClampingThresMax(config.clamping_thres_max);
  tree_->setOccupancyThres(config.occupancy_thres);
}

Eigen::Isometry3d OccupancyMap::T_base_map() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = config_.map_origin_base_m;
  return T;
}

void OccupancyMap::Clear() { tree_->clear(); }

VoxelState OccupancyMap::Query(const Eigen::Vector3d& p_base) const {
  if (!p_base.allFinite()) return VoxelState::kUnknown;
  const Eigen::Vector3d p = p_base - config_.map_origin_base_m;
  const octomap::OcTreeNode* node = tree_->search(p.x(), p.y(), p.z());
  if (node == nullptr) return VoxelState::kUnknown;
  return tree_->isNodeOccupied(node) ? VoxelState::kOccupied : VoxelState::kFree;
}

void OccupancyMap::CastRay(const octomap::point3d& origin_map, const octomap::point3d& end_map,
                           bool end_is_free) {
  ++stats_.num_rays;
  // The ray's voxels exclude the end voxel; none are visited outside the tree's key range.
  rays_.Traverse(origin_map, end_map, [this](const octomap::OcTreeKey& k) { free_keys_.Insert(k); });
  if (end_is_free) {
    octomap::OcTreeKey end_key;
    if (rays_.CoordToKey(end_map, &end_key)) free_keys_.Insert(end_key);
  }
}

Status OccupancyMap::Integrate(const DepthFrame& frame) {
  stats_ = IntegrationStats{};
  // Validated before the origin is read, so a bad pose is reported as such.
  if (Status s = ValidateDepthFrame(frame); !s.ok()) return s;
  try {
    const Eigen::Vector3f offset = config_.map_origin_base_m.cast<float>();
    const Eigen::Vector3f o = frame.T_base_camera.translation().cast<float>() - offset;
    const octomap::point3d origin_map(o.x(), o.y(), o.z());
    octomap::OcTreeKey origin_key;
    if (!tree_->coordToKeyChecked(origin_map, origin_key)) {
      return OutOfRange("camera origin outside the octree's extent");
    }
    const auto to_map = [&offset](const Eigen::Vector3f& p_base) {
      const Eigen::Vector3f p = p_base - offset;
      return octomap::point3d(p.x(), p.y(), p.z());
    };
    const float table_top_z =
        config_.drop_table_returns
            ? static_cast<float>(config_.table_z_m + config_.table_margin_m)
            : -std::numeric_limits<float>::infinity();

    hit_keys_.Clear();
    free_target_keys_.Clear();
    free_keys_.Clear();
    // One pass over the pixels sorts the returns into hits and free targets (table returns and
    // free-ray ends); without discretization their rays are cast right away. Neighbouring pixels
    // mostly fall into the same voxel: remembering the last key of each kind skips most hash
    // probes. The tree is not touched until every pixel has been read.
    std::uint64_t last_hit = ~std::uint64_t{0}, last_free = ~std::uint64_t{0};
    const auto free_target = [&](const octomap::point3d& p, std::uint64_t packed) {
      ++stats_.num_free_targets;
      if (!config_.discretize) {
        CastRay(origin_map, p, /*end_is_free=*/true);
      } else if (packed != last_free) {
        free_target_keys_.Insert(packed);
        last_free = packed;
      }
    };
    const Status visited = depth_to_points_.Visit(
        frame,
        [&](const Eigen::Vector3f& /*p_camera*/, const Eigen::Vector3f& p_base) {
          const octomap::point3d p = to_map(p_base);
          octomap::OcTreeKey key;
          if (!rays_.CoordToKey(p, &key)) return;
          const std::uint64_t packed = VoxelKeySet::Pack(key);
          if (p_base.z() < table_top_z) {
            free_target(p, packed);
            return;
          }
          ++stats_.num_hits;
          if (packed != last_hit) {
            hit_keys_.Insert(packed);
            last_hit = packed;
          }
          if (!config_.discretize) CastRay(origin_map, p, /*end_is_free=*/false);
        },
        [&](const Eigen::Vector3f& p_base) {
          const octomap::point3d p = to_map(p_base);
          octomap::OcTreeKey key;
          if (rays_.CoordToKey(p, &key)) free_target(p, VoxelKeySet::Pack(key));
        });
    if (!visited.ok()) return visited;
    const VoxelKeySet* hits = &hit_keys_;
    if (config_.discretize) {
      // Every ray voxel lies in the key box of the origin and the ray ends: a bitmap there.
      octomap::OcTreeKey lo = origin_key, hi = origin_key;
      for (const VoxelKeySet* set : {&hit_keys_, &free_target_keys_}) {
        for (std::uint64_t k : set->keys()) {
          const octomap::OcTreeKey e = VoxelKeySet::Unpack(k);
          for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], e[a]);
            hi[a] = std::max(hi[a], e[a]);
          }
        }
      }
      free_keys_.SetBox(lo, hi);
      // The update loop below asks, for every free voxel, whether it was hit: a bitmap over the
      // same box answers that without a hash probe (a cache miss) per voxel.
      hit_box_.Clear();
      if (hit_box_.SetBox(lo, hi)) {
        for (std::uint64_t k : hit_keys_.keys()) hit_box_.Insert(k);
        hits = &hit_box_;
      }
      for (std::uint64_t k : hit_keys_.keys()) {
        CastRay(origin_map, tree_->keyToCoord(VoxelKeySet::Unpack(k)), /*end_is_free=*/false);
      }
      for (std::uint64_t k : free_target_keys_.keys()) {
        CastRay(origin_map, tree_->keyToCoord(VoxelKeySet::Unpack(k)), /*end_is_free=*/true);
      }
    }

    // Hits win over misses within a frame. Lazy updates skip the inner-node bookkeeping per
    // voxel; one updateInnerOccupancy pass restores it before the tree is read.
    for (std::uint64_t k : free_keys_.keys()) {
      if (hits->Contains(k)) continue;
      tree_->updateNode(VoxelKeySet::Unpack(k), false, /*lazy_eval=*/true);
      ++stats_.num_free_updates;
    }
    for (std::uint64_t k : hit_keys_.keys()) {
      tree_->updateNode(VoxelKeySet::Unpack(k), true, /*lazy_eval=*/true);
      ++stats_.num_hit_updates;
    }
    tree_->updateInnerOccupancy();
  } catch (const std::exception& e) {
    return Internal(std::string("OccupancyMap::Integrate: ") + e.what());
  }
  return Status::Ok();
}

}  // namespace pathformer
