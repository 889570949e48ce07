#include "pathformer/perception/occluded_extent.h"

#include <algorithm>
#include <cmath>

namespace pathformer {
namespace {

constexpr double kPi = 3.14159265358979323846;

double WrapHalfPi(double a) {  // to [-pi/2, pi/2), the fit's yaw convention
  while (a >= kPi / 2) a -= kPi;
  while (a < -kPi / 2) a += kPi;
  return a;
}

// Whether a measured extent v fits a class range [lo, hi]: a closed extent within it (give or
// take tol), an open one (a lower bound) at most hi + tol.
bool Fits(double v, bool open, double lo, double hi, double tol) {
  return open ? v <= hi + tol : (v >= lo - tol && v <= hi + tol);
}

}  // namespace

int OccludedExtent::Probe(const DepthImageView& im, const TablePlane& plane, const Eigen::Vector2d& xy,
                          double top_h) const {
  const Eigen::Vector3d& nb = plane.normal_base;
  // The point at the top's height above the plane: normal . p + offset = top_h.
  const double z = (top_h - plane.offset_m - nb.x() * xy.x() - nb.y() * xy.y()) / nb.z();
  const Eigen::Vector3d pc = im.T_camera_base * Eigen::Vector3d(xy.x(), xy.y(), z);
  if (!(pc.z() > 1e-3)) return 1;  // behind the camera: out of view
  const double u = im.fx * pc.x() / pc.z() + im.cx, v = im.fy * pc.y() / pc.z() + im.cy;
  if (!(std::abs(u) < 1e6 && std::abs(v) < 1e6)) return 1;
  const long ui = std::lround(u), vi = std::lround(v);
  if (ui < 0 || vi < 0 || ui >= im.width || vi >= im.height) return 1;
  const float d = im.depth_m[static_cast<std::size_t>(vi) * im.width + ui];
  if (!(std::isfinite(d) && d > 0.0f)) return -1;  // a dropout tells nothing
  return d < pc.z() - config_.hidden_margin_m ? 1 : 0;
}

std::uint8_t OccludedExtent::OpenSides(const DepthImageView& im, const TablePlane& plane,
                                       const ObjectGeometry& g) const {
  if (im.depth_m == nullptr || im.width < 1 || im.height < 1 || config_.probes_per_side < 1) return 0;
  if (!(std::abs(plane.normal_base.z()) > 1e-6)) return 0;
  const double c = std::cos(g.yaw_rad), s = std::sin(g.yaw_rad);
  const Eigen::Vector2d ax(c, s), ay(-s, c);
  const Eigen::Vector2d centre = g.centre_base_m.head<2>();
  const double half_l = 0.5 * g.size_m.x(), half_w = 0.5 * g.size_m.y();
  struct Side {
    Eigen::Vector2d out, along;
    double half_out, half_along;
    std::uint8_t bit;
  };
  const Side sides[4] = {{ax, ay, half_l, half_w, ObjectGeometry::kOpenLongPlus},
                         {-ax, ay, half_l, half_w, ObjectGeometry::kOpenLongMinus},
                         {ay, ax, half_w, half_l, ObjectGeometry::kOpenShortPlus},
                         {-ay, ax, half_w, half_l, ObjectGeometry::kOpenShortMinus}};
  const int n = config_.probes_per_side;
  std::uint8_t open = 0;
  for (const Side& side : sides) {
    int judged = 0, hidden = 0;
    for (int k = 0; k < n; ++k) {
      const double t = n == 1 ? 0.0 : -0.8 + 1.6 * k / (n - 1);
      const Eigen::Vector2d xy = centre + side.out * (side.half_out + config_.probe_out_m) + side.along * (t * side.half_along);
      const int p = Probe(im, plane, xy, g.size_m.z());
      if (p < 0) continue;
      ++judged;
      hidden += p;
    }
    if (hidden > 0 && hidden >= config_.min_hidden_fraction * judged) open |= side.bit;
  }
  return open;
}

namespace {

// Whether base point p lies inside g's footprint rectangle grown by pad_m.
bool InFootprint(const ObjectGeometry& g, const Eigen::Vector2d& p, double pad_m) {
  const Eigen::Vector2d d = p - g.centre_base_m.head<2>();
  const double c = std::cos(g.yaw_rad), s = std::sin(g.yaw_rad);
  return std::abs(d.x() * c + d.y() * s) <= 0.5 * g.size_m.x() + pad_m &&
         std::abs(-d.x() * s + d.y() * c) <= 0.5 * g.size_m.y() + pad_m;
}

}  // namespace

bool OccludedExtent::SameObjectBehind(const DepthImageView& im, const TablePlane& plane, const ObjectGeometry& a,
                                      const ObjectGeometry& b) const {
  if (im.depth_m == nullptr || a.open_sides == 0 || b.open_sides == 0) return false;
  if (!(std::abs(plane.normal_base.z()) > 1e-6)) return false;
  if (a.shape == ObjectShape::kContainer || b.shape == ObjectShape::kContainer) return false;
  const Eigen::Vector2d ca = a.centre_base_m.head<2>(), cb = b.centre_base_m.head<2>();
  const double dist = (cb - ca).norm();
  if (!(dist > 1e-6) || dist > config_.merge_max_distance_m) return false;
  const double ha = a.size_m.z(), hb = b.size_m.z();
  if (std::abs(ha - hb) > std::max(config_.merge_height_m, config_.merge_height_fraction * std::max(ha, hb))) return false;
  if (a.has_color && b.has_color) {
    // Chromaticity and brightness apart: a piece that includes a shaded side face is darker.
    const double sa = a.mean_rgb[0] + a.mean_rgb[1] + a.mean_rgb[2], sb = b.mean_rgb[0] + b.mean_rgb[1] + b.mean_rgb[2];
    if (!(sa > 1.0 && sb > 1.0) || std::min(sa, sb) < config_.merge_min_brightness_ratio * std::max(sa, sb)) return false;
    double d2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double d = a.mean_rgb[k] / sa - b.mean_rgb[k] / sb;
      d2 += d * d;
    }
    if (std::sqrt(d2) > config_.merge_chroma_distance) return false;
  }
  // The gap: the line between the centres outside both footprints (and their probe margin).
  const double top = std::min(ha, hb);
  const int steps = std::max(2, static_cast<int>(std::ceil(dist / std::max(config_.merge_probe_step_m, 1e-3))));
  int hidden = 0;
  for (int k = 1; k < steps; ++k) {
    const Eigen::Vector2d p = ca + (cb - ca) * (static_cast<double>(k) / steps);
    if (InFootprint(a, p, config_.probe_out_m) || InFootprint(b, p, config_.probe_out_m)) continue;
    const int r = Probe(im, plane, p, top);
    if (r == 0) return false;  // the camera sees past the top there: nothing joins them
    hidden += r > 0;
  }
  return hidden > 0;
}

void OccludedExtent::Complete(const ObjectClass& cls, ObjectGeometry* g) {
  if (g == nullptr || g->open_sides == 0 || cls.shape == ObjectShape::kContainer) return;
  if (cls.shape == ObjectShape::kBox && g->shape == ObjectShape::kCylinder) return;  // axes unknown
  const double lo_long = std::max(cls.size_min_m[0], cls.size_min_m[1]);
  const double hi_long = std::max(cls.size_max_m[0], cls.size_max_m[1]);
  const double lo_short = std::min(cls.size_min_m[0], cls.size_min_m[1]);
  const double hi_short = std::min(cls.size_max_m[0], cls.size_max_m[1]);
  const double vl = g->size_m.x(), vs = g->size_m.y();
  const bool ol = g->long_open(), os = g->short_open();
  constexpr double kTol = 0.01;
  if (!Fits(g->size_m.z(), false, cls.size_min_m[2], cls.size_max_m[2], kTol)) return;  // the top is not cut
  // Which class side each measured axis is: as sorted, unless only the swap fits (a long side
  // cut shorter than the short one).
  double target_l, target_s;
  const bool straight = Fits(vl, ol, lo_long, hi_long, kTol) && Fits(vs, os, lo_short, hi_short, kTol);
  const bool swapped = Fits(vl, ol, lo_short, hi_short, kTol) && Fits(vs, os, lo_long, hi_long, kTol);
  if (cls.shape == ObjectShape::kCylinder) {
    target_l = target_s = std::max({vl, vs, lo_long});
  } else if (straight && swapped && ol && os) {
    return;  // cut across both axes and either could be the long side: which way it goes is a guess
  } else if (straight) {
    target_l = lo_long;
    target_s = lo_short;
  } else if (swapped) {
    target_l = lo_short;
    target_s = lo_long;
  } else {
    return;  // the class does not explain the measurement: leave it as seen
  }
  const double c = std::cos(g->yaw_rad), s = std::sin(g->yaw_rad);
  const Eigen::Vector2d ax(c, s), ay(-s, c);
  Eigen::Vector2d shift = Eigen::Vector2d::Zero();
  double new_l = vl, new_s = vs;
  // Grows one axis to target where it is open and short of it; the centre moves half the growth
  // towards the open end (both ends open: the object may go on either way, it stays put).
  auto grow = [&](double v, double target, std::uint8_t plus, std::uint8_t minus, const Eigen::Vector2d& axis,
                  double* out) {
    const bool p = (g->open_sides & plus) != 0, m = (g->open_sides & minus) != 0;
    if (!(p || m) || v >= target) return;
    *out = target;
    if (p != m) shift += axis * (0.5 * (target - v) * (p ? 1.0 : -1.0));
  };
  grow(vl, target_l, ObjectGeometry::kOpenLongPlus, ObjectGeometry::kOpenLongMinus, ax, &new_l);
  grow(vs, target_s, ObjectGeometry::kOpenShortPlus, ObjectGeometry::kOpenShortMinus, ay, &new_s);
  g->centre_base_m.x() += shift.x();
  g->centre_base_m.y() += shift.y();
  if (cls.shape == ObjectShape::kCylinder) {
    const double d = std::max(new_l, new_s);
    g->shape = ObjectShape::kCylinder;
    g->size_m.x() = g->size_m.y() = d;
    g->yaw_rad = 0.0;
    return;
  }
  if (new_s > new_l) {  // keep size_m.x() the long side, along yaw; the open bits follow the axes
    std::swap(new_l, new_s);
    const double turned = g->yaw_rad + kPi / 2;
    g->yaw_rad = WrapHalfPi(turned);
    // After a quarter turn the old short axis +y is the new long axis +x, the old +x the new -y;
    // wrapping the yaw by pi turns both axes round again.
    const bool flip = std::abs(g->yaw_rad - turned) > 1.0;
    const std::uint8_t o = g->open_sides;
    std::uint8_t r = 0;
    if (o & ObjectGeometry::kOpenShortPlus) r |= flip ? ObjectGeometry::kOpenLongMinus : ObjectGeometry::kOpenLongPlus;
    if (o & ObjectGeometry::kOpenShortMinus) r |= flip ? ObjectGeometry::kOpenLongPlus : ObjectGeometry::kOpenLongMinus;
    if (o & ObjectGeometry::kOpenLongPlus) r |= flip ? ObjectGeometry::kOpenShortPlus : ObjectGeometry::kOpenShortMinus;
    if (o & ObjectGeometry::kOpenLongMinus) r |= flip ? ObjectGeometry::kOpenShortMinus : ObjectGeometry::kOpenShortPlus;
    g->open_sides = r;
  }
  g->size_m.x() = new_l;
  g->size_m.y() = new_s;
}

void OccludedExtent::AsBox(ObjectGeometry* g) {
  if (g == nullptr || g->shape != ObjectShape::kCylinder || !(g->rect_size_m.x() > 0.0)) return;
  g->shape = ObjectShape::kBox;
  g->size_m.x() = g->rect_size_m.x();
  g->size_m.y() = g->rect_size_m.y();
  g->yaw_rad = g->rect_yaw_rad;
}

}  // namespace pathformer
