// Is the arm following the set-points it is streamed? The tracking check of a joint stream, and
// the pace at which the stream may advance its trajectory's clock.
//
// Latency (why a grace window): a set-point shows in the measured state only after the command
// path's latency: the daemon's publish, the adapter's servo_j over TCP, the controller's servo
// cycle and the report that carries the angles back. A UFactory Lite 6 in servo mode runs the
// newest set-point at its next control cycle and reports at 100 Hz (port 30003), so on a quiet
// network a set-point shows 20-40 ms after it was sent; on a loaded PC tens of ms more. A measured
// state is therefore compared with every set-point in effect during the grace window before it
// was received (the newest set-point older than the window included): the tracking error of a
// joint is the distance of its measured angle from the interval those set-points span. An arm
// lagging by less than grace_s has error 0 at any speed; a stalled or dragged joint gains error
// at its commanded speed once the set-points it still shows have left the window.
//
// Pace (why): when the command path falls behind (a loaded machine, a slow report), a stream that
// keeps the planned clock runs ahead of the arm until the adapter refuses it (its lead guard) and
// the rest of the task is lost. Pace() is the fraction of real time by which the stream should
// advance the trajectory's clock: 1 while the lead (newest set-point minus measured angle) is
// below pace_lead_rad, falling linearly to min_pace at twice that, slewed at most
// max_pace_rate_per_s so that the commanded acceleration stays bounded (qd * dpace/dt). A stream
// that slows keeps its path (the same samples, later); a stalled joint still trips the check,
// since min_pace > 0 keeps the set-points moving away from it.
//
// Invariants: commands are recorded with non-decreasing times; the window holds the newest
// `capacity` set-points (capacity = grace_s * max_command_hz + 2, allocated once at Create), so
// a stream faster than max_command_hz only makes the check stricter. No allocation after Create.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "pathformer/common/status.h"

namespace pathformer {

class TrackingMonitor {
 public:
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  struct Config {
    double max_error_rad = 0.3;      // tracking error beyond this: the stream must stop
    double grace_s = 0.2;            // set-points of the last grace_s count as on track
    double max_command_hz = 500.0;   // sizes the window
    double pace_lead_rad = 0.12;     // lead where the pace starts to fall; 0 = never slow down
    double min_pace = 0.25;          // reached at a lead of 2 x pace_lead_rad
    double max_pace_rate_per_s = 4.0;// pace change per second (8 rad/s^2 / 2.14 rad/s ~ 3.7)
  };
  struct Report {
    bool ok = true;
    int joint = -1;          // 0-based joint with the largest error (-1: nothing to compare)
    double error_rad = 0.0;  // its distance from the set-points of the window
    double lead_rad = 0.0;   // its newest set-point minus its measured angle (absolute)
  };

  static Status Create(const Config& config, std::unique_ptr<TrackingMonitor>* out);

  // A new stream (a new task): forgets the set-points and the pace.
  void Reset();
  // A set-point published at t_s (steady clock, seconds; non-decreasing).
  void Command(double t_s, const Vector6d& q_rad);
  // The error of a measured state received at t_s. Set-points published after t_s are ignored
  // (the state cannot show them); with none before t_s there is nothing to compare (ok).
  Report Check(double t_s, const Vector6d& q_measured_rad) const;
  // The pace for the next dt_s of the stream, given the newest measured state (in [min_pace, 1],
  // 1 with no set-point yet). Stateful: slewed from the previous call.
  double Pace(const Vector6d& q_measured_rad, double dt_s);

  const Config& config() const { return config_; }
  size_t capacity() const { return t_s_.size(); }

 private:
  explicit TrackingMonitor(const Config& config);
  Config config_;
  std::vector<double> t_s_;     // ring buffer: times
  std::vector<Vector6d> q_;     // ring buffer: set-points
  size_t head_ = 0;             // next slot to write
  size_t count_ = 0;
  double pace_ = 1.0;
};

}  // namespace pathformer
