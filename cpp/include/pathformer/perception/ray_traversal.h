// The voxels one sensor ray crosses, for the octree's leaf grid: a 3D DDA (Amanatides & Woo)
// that visits exactly the keys octomap's OcTreeBaseImpl::computeRayKeys returns, in the same
// order: the origin's voxel, then each voxel crossed before the end's (the end voxel is never
// visited; a ray that starts and ends in one voxel visits nothing). Its arithmetic follows
// octomap's step for step (float direction and length, double crossing distances), so the keys
// are bit-identical (tests/cpp/perception/ray_traversal_test.cc holds it to computeRayKeys on
// random rays). Why not call computeRayKeys: its loop keeps the crossing distances in an array
// indexed by the stepped axis (a store-to-load round trip per voxel) and fills a KeyRay that the
// caller reads again; here they stay in registers and the visitor runs on each key as it is
// reached (measured: ~30 % off OccupancyMap::Integrate at 640x480).
//
// Grid: the octree's leaf keys, key = floor(coordinate / resolution_m) + kKeyOffset per axis,
// valid in [0, 2 * kKeyOffset) (a depth-16 tree); coordinates are in the octree's (map) frame.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

// octomap_types.h first: OcTreeKey.h uses size_t, uint16_t and std::vector without including them.
#include <octomap/octomap_types.h>
#include <octomap/OcTreeKey.h>

namespace pathformer {

class RayTraversal {
 public:
  static constexpr int kKeyOffset = 32768;  // octomap's tree_max_val for a depth-16 tree

  explicit RayTraversal(double resolution_m)
      : resolution_m_(resolution_m), inv_resolution_(1.0 / resolution_m) {}

  double resolution_m() const { return resolution_m_; }

  // octomap's coordToKeyChecked for one axis (same double rounding), false outside the key range
  // and for NaN, without the libm floor call (the largest per-pixel cost without SSE4.1).
  bool CoordToKey(double coordinate, octomap::key_type* key) const {
    const double s = inv_resolution_ * coordinate;
    if (!(s >= -kKeyOffset && s < kKeyOffset)) return false;
    int i = static_cast<int>(s);
    i -= (s < i) ? 1 : 0;  // floor
    *key = static_cast<octomap::key_type>(i + kKeyOffset);
    return true;
  }
  bool CoordToKey(const octomap::point3d& p, octomap::OcTreeKey* key) const {
    return CoordToKey(p(0), &(*key)[0]) && CoordToKey(p(1), &(*key)[1]) &&
           CoordToKey(p(2), &(*key)[2]);
  }
  // The centre of a leaf along one axis (octomap's keyToCoord at full depth).
  double KeyToCoord(octomap::key_type key) const {
    return (static_cast<double>(static_cast<int>(key) - kKeyOffset) + 0.5) * resolution_m_;
  }

  // Calls visit(const octomap::OcTreeKey&) on every voxel computeRayKeys(origin, end) returns.
  // Returns false, visiting nothing, when origin or end lies outside the key range.
  template <typename Visit>
  bool Traverse(const octomap::point3d& origin, const octomap::point3d& end, Visit&& visit) const {
    octomap::OcTreeKey key, key_end;
    if (!CoordToKey(origin, &key) || !CoordToKey(end, &key_end)) return false;
    if (key == key_end) return true;
    visit(static_cast<const octomap::OcTreeKey&>(key));

    // Expressions and their float/double types as in computeRayKeys (bit-identical steps).
    octomap::point3d direction = end - origin;
    const float length = static_cast<float>(direction.norm());
    direction /= length;
    int step[3];
    double t_max[3], t_delta[3];
    for (int i = 0; i < 3; ++i) {
      step[i] = direction(i) > 0.0 ? 1 : (direction(i) < 0.0 ? -1 : 0);
      if (step[i] != 0) {
        double border = KeyToCoord(key[i]);
        border += static_cast<float>(step[i] * resolution_m_ * 0.5);
        t_max[i] = (border - origin(i)) / direction(i);
        t_delta[i] = resolution_m_ / std::fabs(direction(i));
      } else {
        t_max[i] = std::numeric_limits<double>::max();
        t_delta[i] = std::numeric_limits<double>::max();
      }
    }
    // The three crossing distances in registers (scalars, not an indexed array): the loop's
    // only dependency chain is then the add on the axis stepped.
    double tx = t_max[0], ty = t_max[1], tz = t_max[2];
    for (;;) {
      if (tx < ty && tx < tz) {
        key[0] = static_cast<octomap::key_type>(key[0] + step[0]);
        tx += t_delta[0];
      } else if (!(tx < ty) && ty < tz) {
        key[1] = static_cast<octomap::key_type>(key[1] + step[1]);
        ty += t_delta[1];
      } else {
        key[2] = static_cast<octomap::key_type>(key[2] + step[2]);
        tz += t_delta[2];
      }
      if (key == key_end) return true;
      // Past the ray's length without reaching the end voxel (rounding): stop, as octomap does.
      if (std::min(std::min(tx, ty), tz) > length) return true;
      visit(static_cast<const octomap::OcTreeKey&>(key));
    }
  }

 private:
  double resolution_m_;
  double inv_resolution_;
};

}  // namespace pathformer
