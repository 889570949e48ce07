#include "pathformer/perception/lattice_occupancy.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <string>

#include "pathformer/perception/occupancy_map.h"

namespace pathformer {
namespace {

// floor for |x| < 2^31 without a libm call (hot in Rasterize on builds without SSE4.1).
inline int FastFloor(double x) {
  const int i = static_cast<int>(x);
  return i - ((x < i) ? 1 : 0);
}

}  // namespace

void InflateClearance(const LatticeSpec& spec, const ToolClearance& clearance,
                      const std::uint8_t* occupied, std::uint8_t* blocked,
                      std::vector<std::uint8_t>* scratch) {
  const int sx = spec.sx(), sy = spec.sy(), sz = spec.sz();
  const int r = clearance.xy_cells, up = clearance.up_cells;
  const std::size_t n = static_cast<std::size_t>(spec.num_cells());
  scratch->resize(n);
  std::uint8_t* tmp = scratch->data();

  // 1. Upward along z into `blocked`: a cell is hit by the nearest occupied cell at or above it.
  for (int col = 0; col < sx * sy; ++col) {
    const std::uint8_t* occ = occupied + static_cast<std::size_t>(col) * sz;
    std::uint8_t* out = blocked + static_cast<std::size_t>(col) * sz;
    int nearest_above = std::numeric_limits<int>::max() / 2;
    for (int k = sz - 1; k >= 0; --k) {
      if (occ[k]) nearest_above = k;
      out[k] = (nearest_above - k <= up) ? 1 : 0;
    }
  }
  // 2. Along x into tmp: slab i (sy * sz contiguous bytes) = OR of slabs i - r .. i + r.
  const std::size_t slab = static_cast<std::size_t>(sy) * sz;
  for (int i = 0; i < sx; ++i) {
    std::uint8_t* dst = tmp + i * slab;
    std::fill(dst, dst + slab, std::uint8_t{0});
    for (int ii = std::max(0, i - r); ii <= std::min(sx - 1, i + r); ++ii) {
      const std::uint8_t* src = blocked + ii * slab;
      for (std::size_t c = 0; c < slab; ++c) dst[c] |= src[c];
    }
  }
  // 3. Along y back into `blocked`: row (i, j) (sz contiguous bytes) = OR of rows j - r .. j + r.
  for (int i = 0; i < sx; ++i) {
    for (int j = 0; j < sy; ++j) {
      std::uint8_t* dst = blocked + i * slab + static_cast<std::size_t>(j) * sz;
      std::fill(dst, dst + sz, std::uint8_t{0});
      for (int jj = std::max(0, j - r); jj <= std::min(sy - 1, j + r); ++jj) {
        const std::uint8_t* src = tmp + i * slab + static_cast<std::size_t>(jj) * sz;
        for (int k = 0; k < sz; ++k) dst[k] |= src[k];
      }
    }
  }
}

void InflateClearanceReference(const LatticeSpec& spec, const ToolClearance& clearance,
                               const std::uint8_t* occupied, std::uint8_t* blocked) {
  const int r = clearance.xy_cells, up = clearance.up_cells;
  for (int f = 0; f < spec.num_cells(); ++f) {
    const Cell c = spec.unflat(f);
    bool hit = false;
    for (int dx = -r; dx <= r && !hit; ++dx) {
      for (int dy = -r; dy <= r && !hit; ++dy) {
        for (int dz = 0; dz <= up && !hit; ++dz) {
          const Cell n{c[0] + dx, c[1] + dy, c[2] + dz};
          hit = spec.in_bounds(n) && occupied[spec.flat(n)] != 0;
        }
      }
    }
    blocked[f] = hit ? 1 : 0;
  }
}

Status LatticeOccupancy::Create(const LatticeSpec& spec, const Config& config,
                                std::unique_ptr<LatticeOccupancy>* out) {
  if (out == nullptr) return InvalidArgument("LatticeOccupancy::Create: null output");
  if (!(spec.resolution_m > 0.0) || !std::isfinite(spec.resolution_m) || spec.sx() < 1 ||
      spec.sy() < 1 || spec.sz() < 1) {
    return InvalidArgument("LatticeOccupancy: empty lattice or bad resolution");
  }
  if (config.clearance.xy_cells < 0 || config.clearance.up_cells < 0) {
    return InvalidArgument("LatticeOccupancy: tool clearance must be >= 0 cells");
  }
  try {
    out->reset(new LatticeOccupancy(spec, config));
  } catch (const std::exception& e) {
    return Internal(std::string("LatticeOccupancy::Create: ") + e.what());
  }
  return Status::Ok();
}

LatticeOccupancy::LatticeOccupancy(const LatticeSpec& spec, const Config& config)
    : spec_(spec), config_(config) {
  const std::size_t n = static_cast<std::size_t>(spec.num_cells());
  omega_.assign(n, 1);
  occupied_.assign(n, 0);
  observed_.assign(n, 0);
  blocked_.assign(n, 0);
  free_ = omega_;
  scratch_.assign(n, 0);
}

Status LatticeOccupancy::SetOmega(const std::vector<std::uint8_t>& omega) {
  if (omega.size() != omega_.size()) {
    return InvalidArgument("omega has " + std::to_string(omega.size()) + " cells, the lattice " +
                           std::to_string(omega_.size()));
  }
  for (std::size_t i = 0; i < omega.size(); ++i) omega_[i] = omega[i] ? 1 : 0;
  for (std::size_t i = 0; i < omega.size(); ++i) free_[i] = omega_[i] & (blocked_[i] ^ 1);
  return Status::Ok();
}

void LatticeOccupancy::Rasterize(const octomap::OcTree& tree,
                                 const Eigen::Vector3d& map_origin_base_m) {
  std::fill(occupied_.begin(), occupied_.end(), std::uint8_t{0});
  std::fill(observed_.begin(), observed_.end(), std::uint8_t{0});
  const double r = spec_.resolution_m;
  const double inv_r = 1.0 / r;
  // Lattice box (union of all cell cubes) in the map frame.
  const Eigen::Vector3d lo_base((spec_.x_min - 0.5) * r, (spec_.y_min - 0.5) * r,
                                (spec_.z_min - 0.5) * r);
  const Eigen::Vector3d hi_base((spec_.x_max + 0.5) * r, (spec_.y_max + 0.5) * r,
                                (spec_.z_max + 0.5) * r);
  const Eigen::Vector3d lo_map = lo_base - map_origin_base_m;
  const Eigen::Vector3d hi_map = hi_base - map_origin_base_m;
  // Overlaps thinner than this (float coordinates, shared faces) do not count as intersecting.
  constexpr double kEps = 1e-6;
  const int mins[3] = {spec_.x_min, spec_.y_min, spec_.z_min};
  const int maxs[3] = {spec_.x_max, spec_.y_max, spec_.z_max};
  const int sy = spec_.sy(), sz = spec_.sz();
  const octomap::point3d bb_min(static_cast<float>(lo_map.x()), static_cast<float>(lo_map.y()),
                                static_cast<float>(lo_map.z()));
  const octomap::point3d bb_max(static_cast<float>(hi_map.x()), static_cast<float>(hi_map.y()),
                                static_cast<float>(hi_map.z()));
  for (auto it = tree.begin_leafs_bbx(bb_min, bb_max), end = tree.end_leafs_bbx(); it != end;
       ++it) {
    const double half = 0.5 * it.getSize();
    const octomap::OcTreeKey key = it.getKey();
    const unsigned depth = it.getDepth();
    int first[3], last[3];
    bool inside = true;
    for (int a = 0; a < 3 && inside; ++a) {
      const double centre_base = tree.keyToCoord(key[a], depth) + map_origin_base_m[a];
      const double lo = centre_base - half, hi = centre_base + half;
      // Cells c with (c + 1/2) r > lo and (c - 1/2) r < hi, strictly by more than kEps.
      first[a] = std::max(mins[a], FastFloor((lo + kEps) * inv_r - 0.5) + 1);
      last[a] = std::min(maxs[a], -FastFloor(-((hi - kEps) * inv_r + 0.5)) - 1);
      inside = first[a] <= last[a];
    }
    if (!inside) continue;
    const std::uint8_t occ = tree.isNodeOccupied(*it) ? 1 : 0;
    for (int x = first[0]; x <= last[0]; ++x) {
      for (int y = first[1]; y <= last[1]; ++y) {
        const std::size_t row =
            (static_cast<std::size_t>(x - spec_.x_min) * sy + (y - spec_.y_min)) * sz;
        for (int z = first[2]; z <= last[2]; ++z) {
          const std::size_t f = row + (z - spec_.z_min);
          observed_[f] = 1;
          occupied_[f] |= occ;
        }
      }
    }
  }
}

void LatticeOccupancy::FillBelowOccupied() {
  const int sz = spec_.sz();
  const int columns = spec_.sx() * spec_.sy();
  const bool all = config_.column_fill == ColumnFill::kBelowOccupied;
  for (int col = 0; col < columns; ++col) {
    std::uint8_t* occ = occupied_.data() + static_cast<std::size_t>(col) * sz;
    const std::uint8_t* seen = observed_.data() + static_cast<std::size_t>(col) * sz;
    // Walking down; `above` = some cell above is occupied.
    std::uint8_t above = 0;
    for (int k = sz - 1; k >= 0; --k) {
      if (occ[k]) {
        above = 1;
      } else if (all || !seen[k]) {
        occ[k] = above;
      }
    }
  }
}

Status LatticeOccupancy::Update(const octomap::OcTree& tree, const Eigen::Isometry3d& T_base_map) {
  if (!T_base_map.matrix().allFinite() ||
      !T_base_map.linear().isApprox(Eigen::Matrix3d::Identity(), 1e-12)) {
    return InvalidArgument("LatticeOccupancy: T_base_map must be a finite pure translation");
  }
  try {
    Rasterize(tree, T_base_map.translation());
  } catch (const std::exception& e) {
    return Internal(std::string("LatticeOccupancy::Update: ") + e.what());
  }
  if (config_.column_fill != ColumnFill::kNone) FillBelowOccupied();
  InflateClearance(spec_, config_.clearance, occupied_.data(), blocked_.data(), &scratch_);
  for (std::size_t i = 0; i < free_.size(); ++i) free_[i] = omega_[i] & (blocked_[i] ^ 1);
  return Status::Ok();
}

Status LatticeOccupancy::Update(const OccupancyMap& map) {
  return Update(map.tree(), map.T_base_map());
}

}  // namespace pathformer
