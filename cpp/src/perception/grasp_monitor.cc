#include "pathformer/perception/grasp_monitor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace pathformer {
namespace {

bool Finite(const GraspSighting& s) { return s.centre_m.allFinite() && s.size_m.allFinite() && (s.size_m.array() >= 0).all(); }

double XyDist(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return (a.head<2>() - b.head<2>()).norm(); }

// The footprint's sides, longer first (a turned box reports them swapped).
Eigen::Vector2d Sides(const GraspSighting& s) {
  return Eigen::Vector2d(std::max(s.size_m.x(), s.size_m.y()), std::min(s.size_m.x(), s.size_m.y()));
}

}  // namespace

const char* GraspVerdictName(GraspVerdict v) {
  switch (v) {
    case GraspVerdict::kIdle: return "idle";
    case GraspVerdict::kPending: return "pending";
    case GraspVerdict::kHeld: return "held";
    case GraspVerdict::kMissed: return "missed";
    case GraspVerdict::kLost: return "lost";
    case GraspVerdict::kUnknown: return "unknown";
  }
  return "?";
}

void GraspSightings(const std::vector<Track>& tracks, const ObjectCatalogue& catalogue, std::int64_t utime,
                    std::vector<GraspSighting>* out) {
  out->clear();
  for (const Track& t : tracks) {
    const bool matched_now = t.last_seen_utime == utime && t.state != TrackState::kLost && t.state != TrackState::kOccluded;
    if (!matched_now && t.state != TrackState::kOccluded) continue;
    GraspSighting s;
    s.track_id = t.id;
    if (t.class_index >= 0 && t.class_index < static_cast<int>(catalogue.classes.size())) {
      s.label = catalogue.classes[t.class_index].label;
    }
    s.centre_m = t.geometry.centre_base_m;
    s.size_m = t.geometry.axis_aligned_size_m();
    s.seen = matched_now;
    out->push_back(std::move(s));
  }
}

Status GraspMonitor::ValidateConfig(const Config& c) {
  const double pos[] = {c.capture_radius_m, c.capture_below_m, c.min_lift_m, c.carry_radius_m, c.carry_below_m,
                        c.spot_radius_m, c.spot_top_tol_m, c.decide_timeout_s, c.drop_search_radius_m, c.drop_size_tol_m};
  for (double v : pos) {
    if (!(v > 0.0) || !std::isfinite(v)) return InvalidArgument("grasp monitor: every distance and time must be > 0");
  }
  if (!(c.capture_above_m >= 0.0) || !(c.carry_above_m >= 0.0)) return InvalidArgument("grasp monitor: above margins must be >= 0");
  if (!(c.min_rise_fraction > 0.0 && c.min_rise_fraction <= 1.0)) return InvalidArgument("grasp monitor: min_rise_fraction must be in (0, 1]");
  // A held object's top rises by >= min_rise_fraction * min_lift_m: that must not look like "at
  // the spot", or a held grasp could be judged missed.
  if (!(c.spot_top_tol_m < c.min_rise_fraction * c.min_lift_m)) {
    return InvalidArgument("grasp monitor: spot_top_tol_m must be < min_rise_fraction * min_lift_m");
  }
  if (c.confirm_frames < 1) return InvalidArgument("grasp monitor: confirm_frames must be >= 1");
  return Status::Ok();
}

Status GraspMonitor::Closed(std::int64_t utime, const Eigen::Isometry3d& T_base_tcp,
                            const std::vector<GraspSighting>& sightings) {
  if (!T_base_tcp.matrix().allFinite()) return InvalidArgument("grasp monitor: the TCP pose is not finite");
  const Eigen::Vector3d tcp = T_base_tcp.translation();
  verdict_ = GraspVerdict::kPending;
  close_utime_ = last_utime_ = utime;
  lifted_utime_ = 0;
  close_tcp_z_m_ = tcp.z();
  lift_m_ = 0.0;
  run_kind_ = Kind::kNone;
  run_frames_ = 0;
  have_held_ = false;
  close_ids_.clear();
  int best = -1, bad = 0;
  double best_d = config_.capture_radius_m;
  for (size_t i = 0; i < sightings.size(); ++i) {
    const GraspSighting& s = sightings[i];
    if (!Finite(s)) {
      ++bad;
      continue;
    }
    if (s.track_id != 0) close_ids_.push_back(s.track_id);
    const double d = XyDist(s.centre_m, tcp);
    const double below = tcp.z() - s.top_m();
    if (d <= best_d && below <= config_.capture_below_m && below >= -config_.capture_above_m) {
      best = static_cast<int>(i);
      best_d = d;
    }
  }
  if (best < 0) {
    verdict_ = GraspVerdict::kMissed;
    why_ = "nothing under the TCP when the gripper closed";
    return NotFound("grasp monitor: " + why_ + (bad ? " (non-finite sightings ignored)" : ""));
  }
  object_ = sightings[best];
  why_ = "closed on " + (object_.label.empty() ? std::string("an object") : object_.label) + "; not lifted yet";
  if (bad) return InvalidArgument("grasp monitor: " + std::to_string(bad) + " non-finite sightings ignored");
  return Status::Ok();
}

void GraspMonitor::Opened() {
  verdict_ = GraspVerdict::kIdle;
  have_held_ = false;
  run_kind_ = Kind::kNone;
  run_frames_ = 0;
  why_ = "open";
}

bool GraspMonitor::WithGripper(const Eigen::Vector3d& tcp, const GraspSighting& s) const {
  const double below = tcp.z() - s.top_m();
  return XyDist(s.centre_m, tcp) <= config_.carry_radius_m && below <= config_.carry_below_m &&
         below >= -config_.carry_above_m;
}

GraspMonitor::Kind GraspMonitor::Classify(const Eigen::Vector3d& tcp, const std::vector<GraspSighting>& sightings,
                                          const GraspSighting** hit) const {
  const bool deciding = verdict_ == GraspVerdict::kPending || verdict_ == GraspVerdict::kUnknown;
  const double spot_top = object_.top_m();
  const GraspSighting *with = nullptr, *spot = nullptr, *away = nullptr;
  for (const GraspSighting& s : sightings) {
    if (!s.seen || !Finite(s)) continue;  // an occluded track's last pose is no evidence
    if (WithGripper(tcp, s) && (!deciding || s.top_m() - spot_top >= config_.min_rise_fraction * lift_m_)) {
      with = &s;
      continue;
    }
    if (deciding) {
      if (XyDist(s.centre_m, object_.centre_m) <= config_.spot_radius_m &&
          std::abs(s.top_m() - spot_top) <= config_.spot_top_tol_m) {
        spot = &s;
      }
      continue;
    }
    // Held: fallen means below the fingers' band (a frame whose TCP is a few centimetres ahead of
    // the object, the joint state newer than the frame, is not a drop).
    if (tcp.z() - s.top_m() <= config_.carry_below_m) continue;
    const bool same_track = s.track_id != 0 && s.track_id == held_.track_id;
    const bool new_track = std::find(close_ids_.begin(), close_ids_.end(), s.track_id) == close_ids_.end();
    const bool same_size = (Sides(s) - Sides(object_)).cwiseAbs().maxCoeff() <= config_.drop_size_tol_m;
    if (same_track || (new_track && same_size && XyDist(s.centre_m, tcp) <= config_.drop_search_radius_m)) away = &s;
  }
  if (deciding) {
    if (with && !spot) {
      *hit = with;
      return Kind::kWithGripper;
    }
    if (spot && !with) {
      *hit = spot;
      return Kind::kAtSpot;
    }
    return Kind::kNone;  // neither, or both: the camera cannot tell
  }
  if (with) {
    *hit = with;
    return Kind::kWithGripper;
  }
  if (away) {
    *hit = away;
    return Kind::kAway;
  }
  return Kind::kNone;
}

Status GraspMonitor::Update(std::int64_t utime, const Eigen::Isometry3d& T_base_tcp,
                            const std::vector<GraspSighting>& sightings) {
  if (verdict_ == GraspVerdict::kIdle || verdict_ == GraspVerdict::kMissed || verdict_ == GraspVerdict::kLost) {
    last_utime_ = std::max(last_utime_, utime);
    return Status::Ok();
  }
  if (utime <= last_utime_) return InvalidArgument("grasp monitor: a frame not newer than the last one");
  if (!T_base_tcp.matrix().allFinite()) return InvalidArgument("grasp monitor: the TCP pose is not finite");
  last_utime_ = utime;
  const Eigen::Vector3d tcp = T_base_tcp.translation();
  lift_m_ = tcp.z() - close_tcp_z_m_;
  int bad = 0;
  for (const GraspSighting& s : sightings) bad += Finite(s) ? 0 : 1;
  const Status bad_status = bad ? InvalidArgument("grasp monitor: " + std::to_string(bad) + " non-finite sightings ignored")
                                : Status::Ok();
  const bool deciding = verdict_ == GraspVerdict::kPending || verdict_ == GraspVerdict::kUnknown;
  if (deciding && lift_m_ < config_.min_lift_m) {
    run_kind_ = Kind::kNone;  // too low to tell a held object from one left standing
    run_frames_ = 0;
    return bad_status;
  }
  if (deciding && lifted_utime_ == 0) lifted_utime_ = utime;
  const GraspSighting* hit = nullptr;
  const Kind k = Classify(tcp, sightings, &hit);
  if (k == Kind::kWithGripper) {
    held_ = *hit;
    have_held_ = true;
  }
  if (k != run_kind_) run_frames_ = 0;
  run_kind_ = k;
  if (k != Kind::kNone) ++run_frames_;
  const bool confirmed = k != Kind::kNone && run_frames_ >= config_.confirm_frames;
  char b[160];
  if (deciding) {
    if (confirmed && k == Kind::kWithGripper) {
      verdict_ = GraspVerdict::kHeld;
      std::snprintf(b, sizeof(b), "came up with the gripper (top %.0f mm above its spot after a %.0f mm lift)",
                    (hit->top_m() - object_.top_m()) * 1e3, lift_m_ * 1e3);
      why_ = b;
    } else if (confirmed && k == Kind::kAtSpot) {
      verdict_ = GraspVerdict::kMissed;
      std::snprintf(b, sizeof(b), "still standing at its spot after a %.0f mm lift", lift_m_ * 1e3);
      why_ = b;
    } else if (verdict_ == GraspVerdict::kPending && (utime - lifted_utime_) * 1e-6 > config_.decide_timeout_s) {
      verdict_ = GraspVerdict::kUnknown;
      why_ = "the camera could not tell after the lift (occluded or out of view)";
    }
    return bad_status;
  }
  if (confirmed && k == Kind::kAway) {
    verdict_ = GraspVerdict::kLost;
    std::snprintf(b, sizeof(b), "seen away from the gripper at %.0f %.0f %.0f mm (dropped)", hit->centre_m.x() * 1e3,
                  hit->centre_m.y() * 1e3, hit->centre_m.z() * 1e3);
    why_ = b;
  }
  return bad_status;
}

}  // namespace pathformer
