#include "pathformer/trajectory/trajectory_timer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include "pathformer/collision/link_kinematics.h"

namespace pathformer {
namespace {

constexpr int kJ = 6;
constexpr double kInf = std::numeric_limits<double>::infinity();
// |q'_i| below this means joint i does not move along the path here (only q''_i sdot^2 acts).
constexpr double kTinyDerivative = 1e-9;

// Natural cubic spline y(s) through knots (s_j, y_j), all six joints at once. m_ holds the second
// derivatives at the knots (m_0 = m_{n-1} = 0).
class ChordSpline {
 public:
  void Fit(const std::vector<double>& s, const std::vector<Vector6d>& y) {
    s_ = s;
    y_ = y;
    const int n = static_cast<int>(s.size());
    m_.assign(n, Vector6d::Zero());
    if (n < 3) return;
    // Thomas algorithm on the interior equations
    // h_{j-1} m_{j-1} + 2 (h_{j-1} + h_j) m_j + h_j m_{j+1} = 6 (d_j - d_{j-1}), d_j = slope of j.
    std::vector<double> c_prime(n, 0.0);
    std::vector<Vector6d> r_prime(n, Vector6d::Zero());
    for (int j = 1; j < n - 1; ++j) {
      const double h0 = s[j] - s[j - 1], h1 = s[j + 1] - s[j];
      const Vector6d rhs = 6.0 * ((y[j + 1] - y[j]) / h1 - (y[j] - y[j - 1]) / h0);
      const double a = j > 1 ? h0 : 0.0;  // m_0 = 0 drops the first sub-diagonal term
      const double denom = 2.0 * (h0 + h1) - a * c_prime[j - 1];
      c_prime[j] = (j < n - 2 ? h1 : 0.0) / denom;
      r_prime[j] = (rhs - a * r_prime[j - 1]) / denom;
    }
    for (int j = n - 2; j >= 1; --j) m_[j] = r_prime[j] - c_prime[j] * m_[j + 1];
  }

  int num_segments() const { return static_cast<int>(s_.size()) - 1; }
  double knot(int j) const { return s_[j]; }
  const Vector6d& value(int j) const { return y_[j]; }

  // q, q' = dq/ds, q'' on segment j at s (s in [s_j, s_{j+1}]).
  void Eval(int j, double s, Vector6d* q, Vector6d* dq, Vector6d* ddq) const {
    const double h = s_[j + 1] - s_[j];
    const double a = (s_[j + 1] - s) / h, b = (s - s_[j]) / h;  // a + b = 1
    const Vector6d& m0 = m_[j];
    const Vector6d& m1 = m_[j + 1];
    if (q != nullptr) {
      *q = a * y_[j] + b * y_[j + 1] + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * (h * h / 6.0);
    }
    if (dq != nullptr) {
      *dq = (y_[j + 1] - y_[j]) / h + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * (h / 6.0);
    }
    if (ddq != nullptr) *ddq = a * m0 + b * m1;
  }

 private:
  std::vector<double> s_;
  std::vector<Vector6d> y_, m_;
};

// Joint-wise acceleration constraint at one grid point, in path coordinates x = sdot^2,
// u = sddot: -A_i <= q'_i u + q''_i x <= A_i  <=>  c_i x - e_i <= u <= c_i x + e_i
// for the joints that move along the path (active), and x <= x_cap otherwise.
struct PathConstraint {
  Vector6d c = Vector6d::Zero();
  Vector6d e = Vector6d::Zero();
  std::array<bool, kJ> active{};
  double x_max = kInf;  // velocity and acceleration feasibility bound on x

  double UMax(double x) const {
    double u = kInf;
    for (int i = 0; i < kJ; ++i)
      if (active[i]) u = std::min(u, c[i] * x + e[i]);
    return u;
  }
};

PathConstraint MakeConstraint(const Vector6d& dq, const Vector6d& ddq, const Vector6d& v, const Vector6d& a) {
  PathConstraint pc;
  for (int i = 0; i < kJ; ++i) {
    const double adq = std::abs(dq[i]);
    if (adq > kTinyDerivative) {
      pc.active[i] = true;
      pc.c[i] = -ddq[i] / dq[i];
      pc.e[i] = a[i] / adq;
      pc.x_max = std::min(pc.x_max, (v[i] / adq) * (v[i] / adq));
    } else if (std::abs(ddq[i]) > 0.0) {
      pc.x_max = std::min(pc.x_max, a[i] / std::abs(ddq[i]));
    }
  }
  // Some u must satisfy every joint: c_i x - e_i <= c_j x + e_j for all pairs.
  for (int i = 0; i < kJ; ++i) {
    if (!pc.active[i]) continue;
    for (int j = 0; j < kJ; ++j) {
      if (!pc.active[j] || pc.c[i] <= pc.c[j]) continue;
      pc.x_max = std::min(pc.x_max, (pc.e[i] + pc.e[j]) / (pc.c[i] - pc.c[j]));
    }
  }
  // A path point no joint moves at and nothing curves (cannot happen on a chord-length spline
  // of distinct knots) is capped at a finite speed so times stay finite.
  pc.x_max = std::min(pc.x_max, 1e12);
  return pc;
}

}  // namespace

Status JointLimits::FromUrdf(const std::string& urdf_path, JointLimits* out) {
  if (out == nullptr) return InvalidArgument("JointLimits: null output");
  LinkKinematics kinematics;
  Status s = LinkKinematics::FromUrdfFile(urdf_path, &kinematics);
  if (!s.ok()) return s;
  out->lower_rad = kinematics.lower_rad();
  out->upper_rad = kinematics.upper_rad();
  out->max_velocity_rad_s = kinematics.max_velocity_rad_s();
  return Status::Ok();
}

Status TrajectoryTimer::Create(const Config& config, std::unique_ptr<TrajectoryTimer>* out) {
  JointLimits limits;
  Status s = JointLimits::FromUrdf(config.urdf_path.empty() ? std::string(PATHFORMER_DEFAULT_URDF) : config.urdf_path,
                                   &limits);
  if (!s.ok()) return s;
  return Create(config, limits, out);
}

Status TrajectoryTimer::Create(const Config& config, const JointLimits& limits,
                               std::unique_ptr<TrajectoryTimer>* out) {
  if (out == nullptr) return InvalidArgument("TrajectoryTimer: null output");
  for (int i = 0; i < kJ; ++i) {
    const double v = config.max_velocity_rad_s[i], a = config.max_acceleration_rad_s2[i];
    if (!(v > 0.0) || !std::isfinite(v) || !(a > 0.0) || !std::isfinite(a))
      return InvalidArgument("TrajectoryTimer: joint " + std::to_string(i + 1) + " velocity/acceleration limit must be finite and > 0");
    if (v > limits.max_velocity_rad_s[i])
      return InvalidArgument("TrajectoryTimer: joint " + std::to_string(i + 1) + " max_velocity_rad_s " + std::to_string(v) +
                             " exceeds the hardware limit " + std::to_string(limits.max_velocity_rad_s[i]));
    if (!(limits.lower_rad[i] <= limits.upper_rad[i])) return InvalidArgument("TrajectoryTimer: joint limits lower > upper");
  }
  if (!(config.servo_rate_hz > 0.0) || !std::isfinite(config.servo_rate_hz))
    return InvalidArgument("TrajectoryTimer: servo_rate_hz must be > 0");
  if (!(config.path_step_rad > 0.0) || !std::isfinite(config.path_step_rad))
    return InvalidArgument("TrajectoryTimer: path_step_rad must be > 0");
  if (!(config.limit_margin >= 0.0 && config.limit_margin < 0.5))
    return InvalidArgument("TrajectoryTimer: limit_margin must be in [0, 0.5)");
  if (!(config.duplicate_tolerance_rad >= 0.0) || !(config.joint_limit_tolerance_rad >= 0.0) ||
      !(config.max_duration_s > 0.0))
    return InvalidArgument("TrajectoryTimer: tolerances must be >= 0 and max_duration_s > 0");
  out->reset(new TrajectoryTimer(config, limits));
  return Status::Ok();
}

Status TrajectoryTimer::Time(const std::vector<Vector6d>& q_waypoints, TimedTrajectory* out) const {
  int split = -1;
  Status s = TimeSmooth(q_waypoints, out, &split);
  if (s.ok() || split < 0) return s;
  // The spline overshot a joint limit next to waypoint `split`: stop there. Each part is timed on
  // its own (and split again if it overshoots too; two waypoints make a straight segment, which
  // stays inside the box limits), and the parts are joined at rest on the servo grid.
  const std::vector<Vector6d> first(q_waypoints.begin(), q_waypoints.begin() + split + 1);
  const std::vector<Vector6d> second(q_waypoints.begin() + split, q_waypoints.end());
  TimedTrajectory tail;
  s = Time(first, out);
  if (!s.ok()) return s;
  s = Time(second, &tail);
  if (!s.ok()) return s;
  const double offset_s = out->duration_s;
  const size_t n_first = out->size();
  const double dt = 1.0 / config_.servo_rate_hz;
  for (size_t n = 1; n < tail.size(); ++n) {  // tail.q[0] = out->q.back() = waypoint `split`
    out->t_s.push_back(static_cast<double>(n_first - 1 + n) * dt);
    out->q.push_back(tail.q[n]);
    out->qd.push_back(tail.qd[n]);
  }
  for (size_t k = 1; k < tail.waypoint_t_s.size(); ++k) {
    out->waypoint_t_s.push_back(offset_s + tail.waypoint_t_s[k]);
  }
  out->duration_s = out->t_s.back();
  out->max_deviation_rad = std::max(out->max_deviation_rad, tail.max_deviation_rad);
  if (!(out->duration_s <= config_.max_duration_s)) {
    return OutOfRange("TrajectoryTimer: duration " + std::to_string(out->duration_s) + " s exceeds max_duration_s");
  }
  return Status::Ok();
}

Status TrajectoryTimer::TimeSmooth(const std::vector<Vector6d>& q_waypoints, TimedTrajectory* out,
                                   int* split_waypoint) const {
  *split_waypoint = -1;
  if (out == nullptr) return InvalidArgument("TrajectoryTimer: null output");
  *out = TimedTrajectory();
  if (q_waypoints.empty()) return InvalidArgument("TrajectoryTimer: empty path");
  const double tol = config_.joint_limit_tolerance_rad;
  for (size_t k = 0; k < q_waypoints.size(); ++k) {
    const Vector6d& q = q_waypoints[k];
    if (!q.allFinite()) return InvalidArgument("TrajectoryTimer: waypoint " + std::to_string(k) + " is not finite");
    for (int i = 0; i < kJ; ++i) {
      if (q[i] < limits_.lower_rad[i] - tol || q[i] > limits_.upper_rad[i] + tol) {
        std::ostringstream msg;
        msg << "TrajectoryTimer: waypoint " << k << " joint " << i + 1 << " = " << q[i] << " rad outside ["
            << limits_.lower_rad[i] << ", " << limits_.upper_rad[i] << "]";
        return OutOfRange(msg.str());
      }
    }
  }

  // Knots: distinct consecutive waypoints, parameterised by cumulative chord length.
  std::vector<double> knots_s{0.0};
  std::vector<Vector6d> knots_q{q_waypoints[0]};
  std::vector<int> waypoint_knot(q_waypoints.size(), 0);
  for (size_t k = 1; k < q_waypoints.size(); ++k) {
    const Vector6d delta = q_waypoints[k] - knots_q.back();
    if (delta.cwiseAbs().maxCoeff() > config_.duplicate_tolerance_rad) {
      knots_s.push_back(knots_s.back() + delta.norm());
      knots_q.push_back(q_waypoints[k]);
    }
    waypoint_knot[k] = static_cast<int>(knots_q.size()) - 1;
  }
  const double dt = 1.0 / config_.servo_rate_hz;
  if (knots_q.size() == 1) {  // nothing to move: one sample at rest
    out->t_s = {0.0};
    out->q = {knots_q[0]};
    out->qd = {Vector6d::Zero()};
    out->waypoint_t_s.assign(q_waypoints.size(), 0.0);
    return Status::Ok();
  }
  ChordSpline spline;
  spline.Fit(knots_s, knots_q);

  // Grid in s: every knot is a grid point; interval k lies on spline segment grid_seg[k].
  std::vector<double> grid_s;
  std::vector<int> grid_seg, knot_grid(knots_q.size(), 0);
  for (int j = 0; j < spline.num_segments(); ++j) {
    const double s0 = spline.knot(j), h = spline.knot(j + 1) - s0;
    const int n = std::max(2, static_cast<int>(std::ceil(h / config_.path_step_rad)));
    knot_grid[j] = static_cast<int>(grid_s.size());
    for (int m = 0; m < n; ++m) {
      grid_s.push_back(s0 + h * m / n);
      grid_seg.push_back(j);
    }
  }
  knot_grid.back() = static_cast<int>(grid_s.size());
  grid_s.push_back(spline.knot(spline.num_segments()));
  grid_seg.push_back(spline.num_segments() - 1);  // the end point evaluates on the last segment
  const int N = static_cast<int>(grid_s.size()) - 1;  // number of intervals

  const double scale = 1.0 - config_.limit_margin;
  const Vector6d v_plan = scale * config_.max_velocity_rad_s;
  const Vector6d a_plan = scale * config_.max_acceleration_rad_s2;
  std::vector<PathConstraint> constraint(N + 1);
  Vector6d q, dq, ddq;
  for (int k = 0; k <= N; ++k) {
    const int j = grid_seg[k];
    spline.Eval(j, grid_s[k], &q, &dq, &ddq);
    for (int i = 0; i < kJ; ++i) {
      if (q[i] < limits_.lower_rad[i] - tol || q[i] > limits_.upper_rad[i] + tol) {
        // Stop at the interior knot of segment j nearer to the limit it crossed (a segment's
        // spline overshoots next to a waypoint at or near the limit).
        const bool low = q[i] < limits_.lower_rad[i];
        const double bound = low ? limits_.lower_rad[i] : limits_.upper_rad[i];
        const int last_knot = static_cast<int>(knots_q.size()) - 1;
        int knot = std::abs(knots_q[j][i] - bound) <= std::abs(knots_q[j + 1][i] - bound) ? j : j + 1;
        if (knot == 0) knot = 1;
        if (knot == last_knot) knot = last_knot - 1;
        if (knot > 0 && knot < last_knot) {
          for (size_t w = 0; w < waypoint_knot.size(); ++w) {
            if (waypoint_knot[w] == knot) {
              *split_waypoint = static_cast<int>(w);
              break;
            }
          }
        }
        std::ostringstream msg;
        msg << "TrajectoryTimer: the smoothed path between waypoints leaves joint " << i + 1 << " limits near knot " << j;
        return OutOfRange(msg.str());
      }
    }
    // Euclidean distance from the spline point to the straight chord of its own segment.
    const Vector6d chord = spline.value(j + 1) - spline.value(j);
    const double b = std::clamp((q - spline.value(j)).dot(chord) / chord.squaredNorm(), 0.0, 1.0);
    out->max_deviation_rad = std::max(out->max_deviation_rad, (q - spline.value(j) - b * chord).norm());
    constraint[k] = MakeConstraint(dq, ddq, v_plan, a_plan);
  }

  // Backward pass: X[k] = largest x = sdot^2 at s_k from which some admissible u keeps
  // x_{k+1} = x + 2 ds u inside [0, X[k+1]]; the path ends at rest.
  std::vector<double> X(N + 1, 0.0);
  X[N] = 0.0;
  for (int k = N - 1; k >= 0; --k) {
    const double ds = grid_s[k + 1] - grid_s[k];
    const PathConstraint& pc = constraint[k];
    double b = pc.x_max;
    for (int i = 0; i < kJ; ++i) {
      if (!pc.active[i]) continue;
      const double coef = 1.0 + 2.0 * ds * pc.c[i];
      if (coef > 0.0) b = std::min(b, (X[k + 1] + 2.0 * ds * pc.e[i]) / coef);  // can brake enough
      if (coef < 0.0) b = std::min(b, 2.0 * ds * pc.e[i] / -coef);             // x_{k+1} stays >= 0
    }
    X[k] = std::max(0.0, b);
  }
  // Forward pass from rest with the largest admissible acceleration.
  std::vector<double> x(N + 1, 0.0), u(N, 0.0), t(N + 1, 0.0);
  for (int k = 0; k < N; ++k) {
    const double ds = grid_s[k + 1] - grid_s[k];
    const double u_k = std::min(constraint[k].UMax(x[k]), (X[k + 1] - x[k]) / (2.0 * ds));
    x[k + 1] = std::clamp(x[k] + 2.0 * ds * u_k, 0.0, X[k + 1]);
    u[k] = (x[k + 1] - x[k]) / (2.0 * ds);
    const double speed_sum = std::sqrt(x[k]) + std::sqrt(x[k + 1]);
    if (!(speed_sum > 0.0)) return Internal("TrajectoryTimer: zero path speed inside the path (degenerate spline)");
    t[k + 1] = t[k] + 2.0 * ds / speed_sum;
  }
  const double T = t[N];
  if (!(T <= config_.max_duration_s))
    return OutOfRange("TrajectoryTimer: duration " + std::to_string(T) + " s exceeds max_duration_s");

  // Uniform time scaling t' = alpha t (alpha >= 1) rounds the end onto the servo grid and, if the
  // sampled check below finds a violation, slows the whole trajectory (qd / alpha, qdd / alpha^2).
  auto round_alpha = [&](double alpha_min) {
    const double n = std::max(1.0, std::ceil(alpha_min * T * config_.servo_rate_hz - 1e-9));
    return n / (T * config_.servo_rate_hz);
  };
  auto sample = [&](double alpha) {
    const int num = static_cast<int>(std::llround(alpha * T * config_.servo_rate_hz));
    out->t_s.resize(num + 1);
    out->q.resize(num + 1);
    out->qd.resize(num + 1);
    int k = 0;
    for (int n = 0; n <= num; ++n) {
      out->t_s[n] = n * dt;
      if (n == num) {
        out->q[n] = knots_q.back();
        out->qd[n].setZero();
        break;
      }
      const double tu = std::min(out->t_s[n] / alpha, T);
      while (k < N - 1 && t[k + 1] <= tu) ++k;
      const double tau = std::clamp(tu - t[k], 0.0, t[k + 1] - t[k]);
      const double sd0 = std::sqrt(x[k]);
      const double s = std::clamp(grid_s[k] + sd0 * tau + 0.5 * u[k] * tau * tau, grid_s[k], grid_s[k + 1]);
      const double sdot = std::max(0.0, sd0 + u[k] * tau) / alpha;
      spline.Eval(grid_seg[k], s, &out->q[n], &dq, nullptr);
      out->qd[n] = dq * sdot;
    }
    // Worst ratios to the full limits: sample velocity and finite-difference acceleration.
    double ratio_v = 0.0, ratio_a = 0.0;
    for (int n = 0; n <= num; ++n) {
      ratio_v = std::max(ratio_v, out->qd[n].cwiseAbs().cwiseQuotient(config_.max_velocity_rad_s).maxCoeff());
      if (n < num) {
        const Vector6d acc = (out->qd[n + 1] - out->qd[n]) * config_.servo_rate_hz;
        ratio_a = std::max(ratio_a, acc.cwiseAbs().cwiseQuotient(config_.max_acceleration_rad_s2).maxCoeff());
      }
    }
    return std::max(ratio_v, std::sqrt(ratio_a));
  };
  double alpha = round_alpha(1.0);
  double worst = sample(alpha);
  for (int iter = 0; iter < 10 && worst > 1.0; ++iter) {
    alpha = round_alpha(alpha * worst * (1.0 + 1e-6));
    worst = sample(alpha);
  }
  if (worst > 1.0) return Internal("TrajectoryTimer: could not meet the limits after slowing down");

  out->duration_s = out->t_s.back();
  out->waypoint_t_s.resize(q_waypoints.size());
  for (size_t k = 0; k < q_waypoints.size(); ++k) {
    out->waypoint_t_s[k] = std::min(alpha * t[knot_grid[waypoint_knot[k]]], out->duration_s);
  }
  return Status::Ok();
}

}  // namespace pathformer
