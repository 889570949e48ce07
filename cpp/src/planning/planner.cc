#include "pathformer/planning/planner.h"

#include <chrono>
#include <cstdlib>

#include "pathformer/planning/path_metrics.h"

namespace pathformer {

namespace {

// The longest valid, free prefix of a decoded path, and within it the number of cells up to the
// last waypoint reached in order (`keep`) and how many waypoints that is (`reached`).
void ModelPrefix(const DecodeRequest& req, const std::vector<Cell>& model, const LatticeSpec& lattice,
                 int* keep, int* reached) {
  *keep = 0;
  *reached = 0;
  Cell prev = req.start;
  const int n_wp = static_cast<int>(req.waypoints.size());
  for (int t = 0; t < static_cast<int>(model.size()); ++t) {
    const Cell& c = model[t];
    const int d = std::abs(c[0] - prev[0]) + std::abs(c[1] - prev[1]) + std::abs(c[2] - prev[2]);
    if (d != 1 || !lattice.in_bounds(c) || !(*req.free)[lattice.flat(c)]) break;
    if (req.allowed != nullptr && !req.allowed->Allowed(lattice.flat(c))) break;
    if (*reached < n_wp && c == req.waypoints[*reached]) {
      ++*reached;
      *keep = t + 1;
    }
    prev = c;
  }
}

// IsSuccessfulPath, and every cell allowed by req.allowed (when set).
bool Successful(const DecodeRequest& req, const std::vector<Cell>& path, const LatticeSpec& lattice) {
  if (!IsSuccessfulPath(req.start, path, req.waypoints, req.free, lattice)) return false;
  if (req.allowed == nullptr) return true;
  for (const Cell& c : path) {
    if (!req.allowed->Allowed(lattice.flat(c))) return false;
  }
  return true;
}

}  // namespace

int WaypointL1Cells(const DecodeRequest& req) {
  int total = 0;
  Cell prev = req.start;
  for (const Cell& w : req.waypoints) {
    total += std::abs(w[0] - prev[0]) + std::abs(w[1] - prev[1]) + std::abs(w[2] - prev[2]);
    prev = w;
  }
  return total;
}

bool IsDetour(const DecodeRequest& req, std::size_t path_cells, const PlanLatticeOptions& o) {
  if (!(o.detour_ratio > 0.0)) return false;
  return static_cast<double>(path_cells) > o.detour_ratio * WaypointL1Cells(req) + o.detour_extra_cells;
}

LatticeDecoder::Config RetryBeamConfig(int beam_width) {
  LatticeDecoder::Config c;
  c.mode = LatticeDecoder::Mode::kBeam;
  c.beam = beam_width;
  c.beam_prune = 4.0;
  c.beam_speculative_draft = c.speculative_draft;
  c.stop_at_dead_end = true;
  // The head's value, not the exported rollouts: a retry must stay a few ms (the rollout beam
  // costs ~80 ms a request in pathformer_eval and cannot draft), and A* stands behind it.
  c.rollout = false;
  return c;
}

LatticeDecoder::Config WideBeamConfig(int beam_width, double prune_nats) {
  LatticeDecoder::Config c;
  c.mode = LatticeDecoder::Mode::kBeam;
  c.beam = beam_width;
  c.beam_prune = prune_nats;
  c.beam_speculative_draft = c.speculative_draft;
  c.beam_draft_tokens = kWideBeamDraftTokens;
  c.stop_at_dead_end = true;
  c.rollout = false;  // rollouts cannot draft with the beam; width stands in for them
  return c;
}

LatticeDecoder::Config RuntimeDecoderConfig(LatticeDecoder::Mode mode, int beam_width) {
  LatticeDecoder::Config c;
  c.mode = mode;
  if (mode == LatticeDecoder::Mode::kBeam && beam_width > 0) c.beam = beam_width;
  c.stop_at_dead_end = true;  // beam only
  return c;
}

Status PlanLattice(LatticeDecoder* decoder, AStarPlanner* astar, const DecodeRequest& req,
                   PlanResult* result, LatticeDecoder* retry, const PlanLatticeOptions& options) {
  if (decoder == nullptr || astar == nullptr || result == nullptr) {
    return InvalidArgument("PlanLattice: null decoder, planner or result");
  }
  *result = PlanResult();
  Status s = decoder->Decode(req, &result->decode);
  if (!s.ok()) return s;
  const LatticeSpec& lattice = astar->lattice();
  const int n_wp = static_cast<int>(req.waypoints.size());
  // A decode that succeeded is the plan, whole.
  auto take_whole = [&](const std::vector<Cell>& decoded) {
    result->path = decoded;
    result->model_success = true;
    result->model_prefix_len = static_cast<int>(decoded.size());
    result->waypoints_by_model = n_wp;
  };
  if (Successful(req, result->decode.path, lattice)) {
    take_whole(result->decode.path);
    if (retry != nullptr && IsDetour(req, result->decode.path.size(), options)) {
      result->detour_retry = true;
      s = retry->Decode(req, &result->retry_decode);
      if (!s.ok()) return s;
      const std::vector<Cell>& second = result->retry_decode.path;
      if (second.size() < result->decode.path.size() &&
          Successful(req, second, lattice)) {
        take_whole(second);
        result->detour_retry_kept = true;
      }
    }
    return Status::Ok();
  }
  const std::vector<Cell>* model = &result->decode.path;
  int keep = 0;
  int reached = 0;
  ModelPrefix(req, *model, lattice, &keep, &reached);
  if (retry != nullptr) {
    result->used_retry = true;
    s = retry->Decode(req, &result->retry_decode);
    if (!s.ok()) return s;
    const std::vector<Cell>& second = result->retry_decode.path;
    if (Successful(req, second, lattice)) {
      take_whole(second);
      return Status::Ok();
    }
    int keep2 = 0;
    int reached2 = 0;
    ModelPrefix(req, second, lattice, &keep2, &reached2);
    if (reached2 > reached) {
      model = &second;
      keep = keep2;
      reached = reached2;
    }
  }
  result->model_prefix_len = keep;
  result->waypoints_by_model = reached;
  result->path.assign(model->begin(), model->begin() + keep);
  const Cell from = keep > 0 ? (*model)[keep - 1] : req.start;
  const std::vector<Cell> rest(req.waypoints.begin() + reached, req.waypoints.end());
  std::vector<Cell> tail;
  const auto t0 = std::chrono::steady_clock::now();
  s = astar->PlanThrough(*req.free, from, rest, &tail, req.allowed);
  result->astar_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  result->used_fallback = true;
  if (!s.ok()) {
    result->path.clear();
    return NoSolution("model failed and the A* fallback found no path: " + s.message());
  }
  result->path.insert(result->path.end(), tail.begin(), tail.end());
  return Status::Ok();
}

}  // namespace pathformer
