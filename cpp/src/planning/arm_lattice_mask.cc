#include "pathformer/planning/arm_lattice_mask.h"

#include <chrono>
#include <cmath>
#include <limits>

namespace pathformer {
namespace {

// float bounds that contain the double box (rounded outwards).
float Down(double v) { return std::nextafter(static_cast<float>(v), -std::numeric_limits<float>::infinity()); }
float Up(double v) { return std::nextafter(static_cast<float>(v), std::numeric_limits<float>::infinity()); }

}  // namespace

Status ArmLatticeMask::Create(const LatticeSpec& lattice, IkSolver* ik, CollisionChecker* collision,
                              const Config& config, std::unique_ptr<ArmLatticeMask>* out) {
  if (ik == nullptr || collision == nullptr || out == nullptr) return InvalidArgument("ArmLatticeMask: null argument");
  if (lattice.num_cells() <= 0 || !(lattice.resolution_m > 0.0)) return InvalidArgument("ArmLatticeMask: empty lattice");
  if (!config.q_root.allFinite() || !(config.tcp_tolerance_m > 0.0)) {
    return InvalidArgument("ArmLatticeMask: q_root must be finite and tcp_tolerance_m > 0");
  }
  std::unique_ptr<ArmLatticeMask> m(new ArmLatticeMask());
  m->lattice_ = lattice;
  m->ik_ = ik;
  m->collision_ = collision;
  m->config_ = config;
  collision->EnvironmentAabbs(config.q_root, &m->aabbs_);
  m->n_shapes_ = static_cast<int>(m->aabbs_.size());
  const std::size_t n = static_cast<std::size_t>(lattice.num_cells());
  m->state_.assign(n, kUnsolved);
  m->q_.assign(n, Vector6d::Zero());
  m->boxes_.assign(n * (m->n_shapes_ + 1) * 6, 0.0f);
  m->verdict_.assign(n, kUnknown);
  m->queue_.reserve(n);
  *out = std::move(m);
  return Status::Ok();
}

void ArmLatticeMask::Solve(int f, const Vector6d& seed) {
  const Cell c = lattice_.unflat(f);
  const Eigen::Vector3d p = lattice_.resolution_m * Eigen::Vector3d(c[0], c[1], c[2]);
  Vector6d q;
  IkSolver::Report rep;
  if (!ik_->SolveToolDown(p, seed, &q, &rep).ok() || rep.pos_err_m > config_.tcp_tolerance_m) {
    state_[f] = kNoIk;
    return;
  }
  ++solved_;
  q_[f] = q;
  if (collision_->InStaticCollision(q)) {
    state_[f] = kStaticHit;
    return;
  }
  collision_->EnvironmentAabbs(q, &aabbs_);
  float* b = &boxes_[static_cast<std::size_t>(f) * (n_shapes_ + 1) * 6];
  Eigen::AlignedBox3d all;  // empty
  for (int s = 0; s < n_shapes_; ++s) {
    const Eigen::AlignedBox3d& box = aabbs_[s];
    all.extend(box);
    float* o = b + 6 * (s + 1);
    for (int a = 0; a < 3; ++a) {
      o[a] = Down(box.min()[a]);
      o[3 + a] = Up(box.max()[a]);
    }
  }
  for (int a = 0; a < 3; ++a) {
    b[a] = Down(all.min()[a]);
    b[3 + a] = Up(all.max()[a]);
  }
  state_[f] = kSolved;
}

Status ArmLatticeMask::Prepare(const std::vector<uint8_t>& region) {
  if (static_cast<int>(region.size()) != lattice_.num_cells()) return InvalidArgument("ArmLatticeMask::Prepare: region has the wrong size");
  Eigen::Isometry3d T;
  Status s = ik_->model().Forward(config_.q_root, &T);
  if (!s.ok()) return s;
  // The sweep starts at the region cell nearest the root's TCP (a linear scan, once).
  const Eigen::Vector3d p_root = T.translation();
  int root = -1;
  double best = std::numeric_limits<double>::infinity();
  for (int f = 0; f < lattice_.num_cells(); ++f) {
    if (region[f] == 0) continue;
    const Cell c = lattice_.unflat(f);
    const double d = (lattice_.resolution_m * Eigen::Vector3d(c[0], c[1], c[2]) - p_root).squaredNorm();
    if (d < best) {
      best = d;
      root = f;
    }
  }
  if (root < 0) return Status::Ok();
  // Breadth-first over the region's 6-neighbourhood, each cell seeded by the one it was reached
  // from; cells already solved keep their configuration (and seed their neighbours).
  queue_.clear();
  std::vector<uint8_t> seen(region.size(), 0);
  queue_.push_back(root);
  seen[root] = 1;
  if (state_[root] == kUnsolved) Solve(root, config_.q_root);
  for (std::size_t head = 0; head < queue_.size(); ++head) {
    const int f = queue_[head];
    const Cell c = lattice_.unflat(f);
    for (const auto& m : kMoves) {
      const Cell n{c[0] + m[0], c[1] + m[1], c[2] + m[2]};
      if (!lattice_.in_bounds(n)) continue;
      const int g = lattice_.flat(n);
      if (region[g] == 0 || seen[g]) continue;
      seen[g] = 1;
      if (state_[g] == kUnsolved) Solve(g, state_[f] == kNoIk ? config_.q_root : q_[f]);
      queue_.push_back(g);
    }
  }
  return Status::Ok();
}

bool ArmLatticeMask::CellConfiguration(const Cell& c, Vector6d* q) {
  if (!lattice_.in_bounds(c)) return false;
  const int f = lattice_.flat(c);
  if (state_[f] == kUnsolved) {
    Vector6d seed = config_.q_root;
    for (const auto& m : kMoves) {
      const Cell n{c[0] + m[0], c[1] + m[1], c[2] + m[2]};
      if (!lattice_.in_bounds(n)) continue;
      const uint8_t st = state_[lattice_.flat(n)];
      if (st == kSolved || st == kStaticHit) {
        seed = q_[lattice_.flat(n)];
        break;
      }
    }
    Solve(f, seed);
  }
  if (state_[f] == kNoIk) return false;
  *q = q_[f];
  return true;
}

bool ArmLatticeMask::Collides(int f, Stats* stats) {
  const float* b = &boxes_[static_cast<std::size_t>(f) * (n_shapes_ + 1) * 6];
  auto touches = [&](const float* o) {
    return collision_->EnvironmentMayTouch(Eigen::Vector3d(o[0], o[1], o[2]), Eigen::Vector3d(o[3], o[4], o[5]));
  };
  if (!touches(b)) return false;
  ++stats->cells_union_hit;
  bool any = false;
  for (int s = 1; s <= n_shapes_ && !any; ++s) any = touches(b + 6 * s);
  if (!any) return false;
  ++stats->cells_shape_hit;
  // The slices of each shape (tighter than a tilted link's AABB), then the full check.
  if (!collision_->EnvironmentMayTouchAt(q_[f])) return false;
  ++stats->cells_slice_hit;
  if (!config_.exact) return true;
  ++stats->cells_exact;
  return collision_->InCollision(q_[f]);
}

void ArmLatticeMask::SyncVersion() {
  if (verdict_version_ != collision_->environment_version()) {
    std::fill(verdict_.begin(), verdict_.end(), kUnknown);
    verdict_version_ = collision_->environment_version();
  }
}

bool ArmLatticeMask::CellAllowed(int f) {
  if (f < 0 || f >= lattice_.num_cells()) return false;
  SyncVersion();
  if (verdict_[f] != kUnknown) return verdict_[f] == kFree;
  const auto t0 = std::chrono::steady_clock::now();
  Vector6d q;
  if (state_[f] == kUnsolved) CellConfiguration(lattice_.unflat(f), &q);
  Stats unused;
  bool hit = false;
  if (state_[f] == kStaticHit) {
    hit = true;
  } else if (state_[f] == kSolved) {
    hit = Collides(f, &unused);
  }
  verdict_[f] = hit ? kHit : kFree;
  ++lazy_checks_;
  lazy_ms_ += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return !hit;
}

Status ArmLatticeMask::Apply(const std::vector<uint8_t>& free, std::vector<uint8_t>* out, Stats* stats_out) {
  const auto t0 = std::chrono::steady_clock::now();
  if (out == nullptr) return InvalidArgument("ArmLatticeMask::Apply: null output");
  if (static_cast<int>(free.size()) != lattice_.num_cells()) return InvalidArgument("ArmLatticeMask::Apply: free mask has the wrong size");
  Stats stats;
  SyncVersion();
  out->assign(free.begin(), free.end());
  Vector6d q;
  for (int f = 0; f < lattice_.num_cells(); ++f) {
    if (free[f] == 0) continue;
    ++stats.cells_free;
    if (state_[f] == kUnsolved) CellConfiguration(lattice_.unflat(f), &q);
    bool hit = false;
    switch (state_[f]) {
      case kNoIk:
        ++stats.cells_no_ik;
        continue;
      case kStaticHit:
        hit = true;
        break;
      default:
        if (verdict_[f] == kUnknown) verdict_[f] = Collides(f, &stats) ? kHit : kFree;
        hit = verdict_[f] == kHit;
    }
    if (hit) {
      (*out)[f] = 0;
      ++stats.cells_masked;
    }
  }
  stats.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (stats_out != nullptr) *stats_out = stats;
  return Status::Ok();
}

}  // namespace pathformer
