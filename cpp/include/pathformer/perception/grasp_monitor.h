// Whether a grasp held, judged from what the camera sees: a gripper that reports neither its width
// nor a grasp (the Lite 6's) leaves the daemon only its perception and its own commands.
//
// Inputs, per perception frame: the tracker's objects (sightings: every track this frame matched,
// plus the occluded ones at their last pose), the TCP pose in the base frame (forward kinematics of
// the measured joints) and whether the gripper was commanded closed (Closed() / Opened()).
//
// The object of a grasp is the sighting under the TCP when the gripper closes (footprint centre
// within capture_radius_m of the TCP in the table plane, top face at most capture_below_m below it).
// Its spot (footprint centre and top) is kept. Once the TCP has risen min_lift_m above where it
// closed, every frame is one of
//   with the gripper: a sighting whose footprint is within carry_radius_m of the TCP, whose top is
//                     within [tcp_z - carry_below_m, tcp_z + carry_above_m] and has risen at least
//                     min_rise_fraction of the lift above the spot's top;
//   at the spot:      a sighting within spot_radius_m of the spot whose top is within spot_top_tol_m
//                     of the spot's top (the object did not come up);
//   neither (or both): the camera cannot tell (occluded, out of view, a frame that is ambiguous).
// confirm_frames consecutive frames of one kind decide: held or missed. A held grasp is then
// watched: the object seen away from the gripper (its track, or a new sighting of its footprint
// size below the fingers within drop_search_radius_m) for confirm_frames frames -> lost. Plain
// absence never declares a drop: while carried, the arm or a container wall hides the object.
//
// The rule when the camera cannot tell: Verdict() stays kPending; after decide_timeout_s of lift
// without a decision it is kUnknown. The caller treats kUnknown as a held grasp that is not
// verified (no evidence of a miss: a miss leaves the object visible at its spot, in the camera's
// view of the table) and keeps the carry watched for a drop.
//
// Pure computation: no I/O, no threads, no allocation per frame beyond the caller's vectors.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "pathformer/common/status.h"
#include "pathformer/perception/object_catalogue.h"
#include "pathformer/perception/object_tracker.h"

namespace pathformer {

struct GraspSighting {
  int track_id = 0;                                      // the tracker's id (0: none)
  std::string label;                                     // for the log and the task; "" unknown
  Eigen::Vector3d centre_m = Eigen::Vector3d::Zero();    // box centre, base frame
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();      // full extents (footprint x, y; height z)
  bool seen = true;  // matched in this frame; false: occluded, the last pose kept (never evidence)
  double top_m() const { return centre_m.z() + 0.5 * size_m.z(); }
};

// The tracker's state after a frame at utime as sightings: tracks matched in that frame (tentative
// ones too: a moving object's track may be young) are seen; occluded ones are not; lost ones and
// tentative ones not matched now are left out.
void GraspSightings(const std::vector<Track>& tracks, const ObjectCatalogue& catalogue, std::int64_t utime,
                    std::vector<GraspSighting>* out);

enum class GraspVerdict {
  kIdle,     // the gripper is open
  kPending,  // closed: not lifted enough yet, or no decision so far
  kHeld,     // the object came up with the gripper
  kMissed,   // the object stayed at its spot after the lift (or nothing was under the TCP)
  kLost,     // held, then seen away from the gripper (dropped)
  kUnknown,  // lifted for decide_timeout_s and the camera could not tell
};
const char* GraspVerdictName(GraspVerdict v);

class GraspMonitor {
 public:
  struct Config {
    // Capture at the close: the daemon's final approach stops the TCP about 6 mm above the top
    // face; 5 cm in the plane covers a detection off by the lattice rounding (<= 14 mm) plus a
    // large object's centre; 6 cm below lets the fingers close around a top that is lower.
    double capture_radius_m = 0.05;
    double capture_below_m = 0.06;
    double capture_above_m = 0.02;  // a top above the TCP by more is not under the fingers
    // The lift that makes a miss visible: 3 cm is > 2 x the depth noise at 1 m (a few mm) plus
    // the tracker's still_m; more than the daemon's back-off after the close (<= 25 mm), so the
    // verdict comes from the carry's rise.
    double min_lift_m = 0.03;
    // With the gripper: the object hangs below the fingers; a slip moves it up to 3 cm sideways
    // and 1 cm down, a box's centre may lie 4 cm off the TCP on a long side.
    double carry_radius_m = 0.06;
    double carry_below_m = 0.05;
    double carry_above_m = 0.02;
    // A seen top rises with the lift (the height grid reports the box down to the table, so the
    // centre rises half as much: the top is what is compared). Half the lift leaves room for noise.
    double min_rise_fraction = 0.5;
    // At the spot: a still object's footprint centre moves less than the tracker's gate noise; its
    // top within 12 mm (< min_lift_m * min_rise_fraction) did not come up.
    double spot_radius_m = 0.02;
    double spot_top_tol_m = 0.012;
    // Two frames agree before a verdict: one spurious segment (a finger's edge the self-filter
    // missed) does not decide a grasp.
    int confirm_frames = 2;
    // The camera cannot tell for this long after the lift: kUnknown (the caller's rule applies).
    double decide_timeout_s = 1.5;
    // A dropped object lands near where it left the gripper.
    double drop_search_radius_m = 0.15;
    double drop_size_tol_m = 0.02;  // footprint sides of the held object, for a new track
  };

  GraspMonitor() : GraspMonitor(Config{}) {}
  explicit GraspMonitor(const Config& config) : config_(config) {}
  static Status ValidateConfig(const Config& config);

  // The gripper was commanded closed at utime with the TCP at T_base_tcp; sightings are the newest
  // frame's. Picks the object under the TCP. Error (and verdict kMissed): no object under the TCP,
  // a pose or a sighting that is not finite; the monitor is armed either way (Opened() disarms).
  Status Closed(std::int64_t utime, const Eigen::Isometry3d& T_base_tcp, const std::vector<GraspSighting>& sightings);
  // One perception frame (utime strictly newer than the last; an older one is refused).
  Status Update(std::int64_t utime, const Eigen::Isometry3d& T_base_tcp, const std::vector<GraspSighting>& sightings);
  // The gripper opened (released): idle.
  void Opened();

  GraspVerdict verdict() const { return verdict_; }
  // The grasped object as it was when the gripper closed (valid after a successful Closed()).
  const GraspSighting& object() const { return object_; }
  // The newest sighting with the gripper (valid when have_held_sighting()).
  const GraspSighting& held_sighting() const { return held_; }
  bool have_held_sighting() const { return have_held_; }
  // Why the verdict is what it is, for the log and the task's error.
  const std::string& why() const { return why_; }
  double lift_m() const { return lift_m_; }

 private:
  enum class Kind { kNone, kWithGripper, kAtSpot, kAway };
  Kind Classify(const Eigen::Vector3d& tcp_m, const std::vector<GraspSighting>& sightings, const GraspSighting** hit) const;
  bool WithGripper(const Eigen::Vector3d& tcp_m, const GraspSighting& s) const;

  Config config_;
  GraspVerdict verdict_ = GraspVerdict::kIdle;
  GraspSighting object_, held_;
  bool have_held_ = false;
  std::int64_t close_utime_ = 0, last_utime_ = 0, lifted_utime_ = 0;  // lifted: first frame at min_lift_m
  double close_tcp_z_m_ = 0.0, lift_m_ = 0.0;
  std::vector<int> close_ids_;  // tracks present at the close (a dropped object's new track is not one)
  Kind run_kind_ = Kind::kNone;
  int run_frames_ = 0;
  std::string why_;
};

}  // namespace pathformer
