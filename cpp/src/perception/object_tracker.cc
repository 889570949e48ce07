#include "pathformer/perception/object_tracker.h"

#include <algorithm>
#include <cmath>

namespace pathformer {

const char* TrackStateName(TrackState s) {
  switch (s) {
    case TrackState::kTentative: return "tentative";
    case TrackState::kConfirmed: return "confirmed";
    case TrackState::kOccluded: return "occluded";
    case TrackState::kLost: return "lost";
  }
  return "?";
}

ObjectTracker::ObjectTracker(int num_classes, int num_colors, const Config& config)
    : config_(config), num_classes_(std::max(num_classes, 0)), num_colors_(std::max(num_colors, 0)) {
  tracks_.reserve(config_.max_tracks);
}

void ObjectTracker::Associate(const std::vector<FrameObject>& dets) {
  const size_t nt = tracks_.size(), nd = dets.size();
  track_match_.assign(nt, -1);
  det_match_.assign(nd, -1);
  track_visibility_.assign(nt, Visibility::kVisible);
  pairs_.clear();
  for (size_t t = 0; t < nt; ++t) {
    const ObjectGeometry& a = tracks_[t].geometry;
    for (size_t k = 0; k < nd; ++k) {
      const ObjectGeometry& b = dets[k].geometry;
      const double d = (a.centre_base_m.head<2>() - b.centre_base_m.head<2>()).norm();
      const double dh = std::abs(a.size_m.z() - b.size_m.z());
      if (d <= config_.gate_m && dh <= config_.height_gate_m + 0.3 * std::max(a.size_m.z(), b.size_m.z())) {
        pairs_.push_back({d, static_cast<int>(t), static_cast<int>(k)});
      }
    }
  }
  std::sort(pairs_.begin(), pairs_.end(), [](const Pair& x, const Pair& y) { return x.d < y.d; });
  for (const Pair& p : pairs_) {
    if (track_match_[p.t] >= 0 || det_match_[p.k] >= 0) continue;
    track_match_[p.t] = p.k;
    det_match_[p.k] = p.t;
  }
}

void ObjectTracker::Vote(Track* t, const FrameObject& d) {
  if (d.label.class_index >= 0 && d.label.class_index < num_classes_) {
    t->votes[d.label.class_index] += d.label.confidence;
    t->vote_counts[d.label.class_index] += 1;
  }
  if (d.label.color.index >= 0 && d.label.color.index < num_colors_) t->color_votes[d.label.color.index] += 1;
  int best = -1, total = 0;
  for (int c = 0; c < num_classes_; ++c) {
    total += t->vote_counts[c];
    if (best < 0 || t->vote_counts[c] > t->vote_counts[best] ||
        (t->vote_counts[c] == t->vote_counts[best] && t->votes[c] > t->votes[best])) {
      best = c;
    }
  }
  if (best >= 0 && t->vote_counts[best] > 0) {
    t->class_index = best;
    const double share = static_cast<double>(t->vote_counts[best]) / std::max(total, 1);
    t->confidence = share * (t->votes[best] / t->vote_counts[best]);
  }
  int bc = -1;
  for (int c = 0; c < num_colors_; ++c) {
    if (t->color_votes[c] > 0 && (bc < 0 || t->color_votes[c] > t->color_votes[bc])) bc = c;
  }
  t->color_index = bc;
}

namespace {

// Detection d's footprint centre as seen: its fitted rectangle's, before any completion.
Eigen::Vector2d SeenCentre(const ObjectGeometry& d) {
  return d.rect_size_m.x() > 0.0 ? d.rect_centre_m : Eigen::Vector2d(d.centre_base_m.head<2>());
}

}  // namespace

void ObjectTracker::Apply(const std::vector<FrameObject>& dets, std::int64_t utime) {
  const double a = config_.smoothing;
  for (size_t ti = 0; ti < tracks_.size(); ++ti) {
    Track& t = tracks_[ti];
    t.frames += 1;
    const int k = track_match_[ti];
    if (k >= 0) {
      const ObjectGeometry& g = dets[k].geometry;
      // A part seen (open sides) within the footprint the track already has is no sign of motion:
      // the pose stays (the part's own centre and extent depend on what hides the rest, frame by
      // frame). A reported track only: a tentative one has no pose to trust yet.
      const Eigen::Vector2d seen = SeenCentre(g);
      const bool same_part = g.open_sides != 0 && t.reported() && t.seen_open &&
                             (seen - t.seen_centre_m).norm() <= config_.part_still_m &&
                             std::abs(g.size_m.z() - t.geometry.size_m.z()) <= config_.part_still_m;
      t.seen_centre_m = seen;
      t.seen_open = g.open_sides != 0;
      if (!same_part) {
        // Smoothing only while the object stays put (noise); a moving one (carried, pushed) takes
        // the new pose at once so that the gate keeps following it.
        const bool still = (t.geometry.centre_base_m - g.centre_base_m).norm() <= config_.still_m;
        const Eigen::Vector3d c = still ? Eigen::Vector3d((1 - a) * t.geometry.centre_base_m + a * g.centre_base_m)
                                        : g.centre_base_m;
        const Eigen::Vector3d s = still ? Eigen::Vector3d((1 - a) * t.geometry.size_m + a * g.size_m) : g.size_m;
        t.geometry = g;
        t.geometry.centre_base_m = c;
        t.geometry.size_m = s;
      }
      t.hits += 1;
      t.misses = 0;
      t.last_seen_utime = utime;
      Vote(&t, dets[k]);
      const bool consistent = t.hits >= config_.min_hits &&
                              t.hits >= config_.min_hit_ratio * t.frames &&
                              t.confidence >= config_.min_confidence;
      if (t.state == TrackState::kTentative) {
        if (consistent) t.state = TrackState::kConfirmed;
      } else {
        t.state = consistent || t.state != TrackState::kLost ? TrackState::kConfirmed : t.state;
      }
      continue;
    }
    const double unseen_s = (utime - t.last_seen_utime) * 1e-6;
    if (track_visibility_[ti] == Visibility::kVisible) {
      t.misses += 1;
      if (t.state == TrackState::kTentative) {
        if (t.misses >= 2) t.state = TrackState::kLost;  // never established: drop fast
      } else if (t.misses >= config_.lost_after_misses) {
        t.state = TrackState::kLost;
      }
    } else if (t.state == TrackState::kConfirmed || t.state == TrackState::kOccluded) {
      t.state = unseen_s <= config_.occluded_keep_s ? TrackState::kOccluded : TrackState::kLost;
    }
  }
  // Drop lost tracks after lost_keep_s (tentative ones at once).
  tracks_.erase(std::remove_if(tracks_.begin(), tracks_.end(),
                               [&](const Track& t) {
                                 return t.state == TrackState::kLost &&
                                        (t.hits < config_.min_hits ||
                                         (utime - t.last_seen_utime) * 1e-6 > config_.lost_keep_s);
                               }),
                tracks_.end());
  for (size_t k = 0; k < dets.size(); ++k) {
    if (det_match_[k] >= 0 || static_cast<int>(tracks_.size()) >= config_.max_tracks) continue;
    Track t;
    t.id = next_id_++;
    t.geometry = dets[k].geometry;
    t.seen_centre_m = SeenCentre(t.geometry);
    t.seen_open = t.geometry.open_sides != 0;
    t.frames = 1;
    t.hits = 1;
    t.first_utime = t.last_seen_utime = utime;
    t.votes.assign(num_classes_, 0.0);
    t.vote_counts.assign(num_classes_, 0);
    t.color_votes.assign(num_colors_, 0);
    Vote(&t, dets[k]);
    if (config_.min_hits <= 1 && t.confidence >= config_.min_confidence) t.state = TrackState::kConfirmed;
    tracks_.push_back(std::move(t));
  }
}

}  // namespace pathformer
