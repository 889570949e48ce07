// Objects across frames: association, label voting, confidence gating, occlusion and loss.
//
// Each frame's detections are matched to tracks greedily by footprint-centre distance (nearest
// pairs first, within gate_m and a height gate). A matched track takes the detection's pose
// (centre and size averaged while it stays within still_m, else the new pose; yaw the newest) and casts a vote for its label weighted by the
// classifier's confidence (the same part seen again, of an object partly hidden, leaves the pose as
// it is); the track's label is the vote majority and its confidence the
// majority's share times the mean confidence of those votes. A track is reported only once it is
// confirmed: seen in at least min_hits frames and in at least min_hit_ratio of the frames since it
// appeared, with confidence >= min_confidence. An unmatched track whose spot the camera can see
// (the caller's visibility answer) counts a miss and becomes lost after lost_after_misses; one
// whose spot is hidden or out of view becomes occluded and keeps its last pose for
// occluded_keep_s; lost tracks are dropped after lost_keep_s. Unmatched detections start
// tentative tracks. Ids are never reused.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "pathformer/perception/object_classifier.h"
#include "pathformer/perception/object_fit.h"

namespace pathformer {

struct FrameObject {  // one detection of one frame
  ObjectGeometry geometry;
  ObjectLabel label;
};

enum class TrackState { kTentative, kConfirmed, kOccluded, kLost };
const char* TrackStateName(TrackState s);

enum class Visibility { kVisible, kOccluded, kOutOfView };

struct Track {
  int id = 0;
  TrackState state = TrackState::kTentative;
  ObjectGeometry geometry;   // smoothed; the last seen pose while occluded or lost
  int class_index = -1;      // vote majority, -1 = unknown
  double confidence = 0.0;
  int color_index = -1;      // vote majority of the colour names
  int hits = 0;              // frames matched
  int frames = 0;            // frames since it appeared
  int misses = 0;            // consecutive visible misses
  std::int64_t first_utime = 0, last_seen_utime = 0;
  std::vector<double> votes;       // per class: summed confidence
  std::vector<int> vote_counts;    // per class: frames
  std::vector<int> color_votes;    // per colour: frames
  // The last detection as seen (its fitted rectangle's centre, before completion) and whether it
  // was seen in part (open sides).
  Eigen::Vector2d seen_centre_m = Eigen::Vector2d::Zero();
  bool seen_open = false;

  bool reported() const { return state == TrackState::kConfirmed || state == TrackState::kOccluded; }
};

class ObjectTracker {
 public:
  struct Config {
    double gate_m = 0.05;           // centre distance for a match
    double height_gate_m = 0.04;    // plus 30 % of the taller height
    double smoothing = 0.5;         // weight of the new detection in the pose average
    double still_m = 0.01;          // moved more than this: no averaging, the new pose
    // A reported object seen in part again, its seen part within this of the last one's centre
    // (and its height): the pose stays. The part's completion under the hidden rest can differ
    // from frame to frame (which side the probes find open); the part itself has not moved.
    double part_still_m = 0.015;
    int min_hits = 3;
    double min_hit_ratio = 0.6;
    // The planner's floor (TaskBuilderConfig::min_confidence; the daemon sets it from there): a
    // reported object is one an instruction can name, never one that is seen but ungroundable.
    double min_confidence = 0.5;
    int lost_after_misses = 3;
    double occluded_keep_s = 10.0;
    double lost_keep_s = 2.0;
    int max_tracks = 128;
  };

  ObjectTracker(int num_classes, int num_colors) : ObjectTracker(num_classes, num_colors, Config{}) {}
  ObjectTracker(int num_classes, int num_colors, const Config& config);

  // One frame. visible(p_base) answers whether the camera could see a point where a track was.
  template <typename VisibleFn>
  void Update(const std::vector<FrameObject>& detections, std::int64_t utime, VisibleFn&& visible) {
    Associate(detections);
    for (size_t t = 0; t < tracks_.size(); ++t) {
      Visibility v = Visibility::kVisible;
      if (track_match_[t] < 0) {
        const Track& tr = tracks_[t];
        const Eigen::Vector3d top = tr.geometry.centre_base_m + Eigen::Vector3d(0, 0, 0.5 * tr.geometry.size_m.z());
        v = visible(top);
      }
      track_visibility_[t] = v;
    }
    Apply(detections, utime);
  }

  const std::vector<Track>& tracks() const { return tracks_; }
  void Clear() { tracks_.clear(); }

 private:
  void Associate(const std::vector<FrameObject>& detections);
  void Apply(const std::vector<FrameObject>& detections, std::int64_t utime);
  void Vote(Track* t, const FrameObject& d);

  Config config_;
  int num_classes_, num_colors_;
  int next_id_ = 1;
  std::vector<Track> tracks_;
  std::vector<int> track_match_, det_match_;
  std::vector<Visibility> track_visibility_;
  struct Pair {
    double d;
    int t, k;
  };
  std::vector<Pair> pairs_;
};

}  // namespace pathformer
