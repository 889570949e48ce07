#include "pathformer/trajectory/tracking_monitor.h"

#include <algorithm>
#include <cmath>

namespace pathformer {

Status TrackingMonitor::Create(const Config& c, std::unique_ptr<TrackingMonitor>* out) {
  if (!(c.max_error_rad > 0.0) || !std::isfinite(c.max_error_rad)) {
    return InvalidArgument("tracking: max_error_rad must be > 0");
  }
  if (!(c.grace_s >= 0.0 && c.grace_s <= 5.0)) return InvalidArgument("tracking: grace_s must be in [0, 5] s");
  if (!(c.max_command_hz > 0.0 && c.max_command_hz <= 10000.0)) {
    return InvalidArgument("tracking: max_command_hz must be in (0, 10000]");
  }
  if (!(c.pace_lead_rad >= 0.0) || !std::isfinite(c.pace_lead_rad)) {
    return InvalidArgument("tracking: pace_lead_rad must be >= 0");
  }
  if (!(c.min_pace > 0.0 && c.min_pace <= 1.0)) return InvalidArgument("tracking: min_pace must be in (0, 1]");
  if (!(c.max_pace_rate_per_s > 0.0) || !std::isfinite(c.max_pace_rate_per_s)) {
    return InvalidArgument("tracking: max_pace_rate_per_s must be > 0");
  }
  out->reset(new TrackingMonitor(c));
  return Status::Ok();
}

TrackingMonitor::TrackingMonitor(const Config& c) : config_(c) {
  const size_t n = static_cast<size_t>(std::ceil(c.grace_s * c.max_command_hz)) + 2;
  t_s_.assign(n, 0.0);
  q_.assign(n, Vector6d::Zero());
}

void TrackingMonitor::Reset() {
  head_ = 0;
  count_ = 0;
  pace_ = 1.0;
}

void TrackingMonitor::Command(double t_s, const Vector6d& q_rad) {
  t_s_[head_] = t_s;
  q_[head_] = q_rad;
  head_ = (head_ + 1) % t_s_.size();
  count_ = std::min(count_ + 1, t_s_.size());
}

TrackingMonitor::Report TrackingMonitor::Check(double t_s, const Vector6d& q_meas) const {
  Report r;
  Vector6d lo = Vector6d::Constant(INFINITY), hi = Vector6d::Constant(-INFINITY);
  bool any = false, have_newest = false;
  Vector6d newest = Vector6d::Zero();
  const size_t n = t_s_.size();
  // Newest to oldest: every set-point published by t_s within the window, then the one in
  // effect when the window opened.
  for (size_t k = 0; k < count_; ++k) {
    const size_t i = (head_ + n - 1 - k) % n;
    if (t_s_[i] > t_s) continue;
    if (!have_newest) {
      newest = q_[i];
      have_newest = true;
    }
    lo = lo.cwiseMin(q_[i]);
    hi = hi.cwiseMax(q_[i]);
    any = true;
    if (t_s_[i] < t_s - config_.grace_s) break;
  }
  if (!any) return r;
  double worst = -1.0;
  for (int j = 0; j < 6; ++j) {
    const double e = q_meas[j] < lo[j] ? lo[j] - q_meas[j] : (q_meas[j] > hi[j] ? q_meas[j] - hi[j] : 0.0);
    const double lead = std::abs(newest[j] - q_meas[j]);
    // The joint reported: the largest error, else (all on track) the largest lead.
    const double key = e > 0.0 ? 1e3 + e : lead;
    if (key > worst) {
      worst = key;
      r.joint = j;
      r.error_rad = e;
      r.lead_rad = lead;
    }
  }
  r.ok = !(r.error_rad > config_.max_error_rad) && q_meas.allFinite();
  return r;
}

double TrackingMonitor::Pace(const Vector6d& q_meas, double dt_s) {
  double target = 1.0;
  if (config_.pace_lead_rad > 0.0 && count_ > 0 && q_meas.allFinite()) {
    const size_t newest = (head_ + t_s_.size() - 1) % t_s_.size();
    const double lead = (q_[newest] - q_meas).cwiseAbs().maxCoeff();
    const double x = (lead - config_.pace_lead_rad) / config_.pace_lead_rad;  // 0 .. 1 over the ramp
    target = std::clamp(1.0 - x * (1.0 - config_.min_pace), config_.min_pace, 1.0);
  }
  const double step = config_.max_pace_rate_per_s * std::max(dt_s, 0.0);
  pace_ = std::clamp(target, pace_ - step, pace_ + step);
  pace_ = std::clamp(pace_, config_.min_pace, 1.0);
  return pace_;
}

}  // namespace pathformer
