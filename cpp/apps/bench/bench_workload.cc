#include "bench_workload.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>

#include "pathformer/policy/onnx_policy.h"

namespace pathformer::bench {

Status GenerateCorpus(const std::string& python, const std::string& source_dir, int n, int seed,
                      const std::string& out_dir) {
  if (python.empty()) {
    return FailedPrecondition("no Python to generate the corpus with: pass --python PATH or --corpus DIR");
  }
  if (access(python.c_str(), X_OK) != 0) {
    return NotFound("python '" + python + "' is not an executable file");
  }
  const std::string work_dir = source_dir + "/python_train";
  const std::string n_text = std::to_string(n), seed_text = std::to_string(seed);
  std::vector<const char*> argv = {python.c_str(), "-m",  "pathformer.cli", "corpus",
                                   "--n",          n_text.c_str(), "--seed", seed_text.c_str(),
                                   "--out",        out_dir.c_str(), "--quiet", "--workers",
                                   "1",            nullptr};
  std::fflush(stdout);
  const pid_t pid = fork();
  if (pid < 0) return Internal(std::string("fork failed: ") + std::strerror(errno));
  if (pid == 0) {
    // Child: no allocation-heavy work here, just redirect and exec.
    if (chdir(work_dir.c_str()) != 0) _exit(126);
    dup2(STDERR_FILENO, STDOUT_FILENO);
    execv(python.c_str(), const_cast<char* const*>(argv.data()));
    _exit(127);
  }
  int wstatus = 0;
  while (waitpid(pid, &wstatus, 0) < 0) {
    if (errno != EINTR) return Internal(std::string("waitpid failed: ") + std::strerror(errno));
  }
  if (!WIFEXITED(wstatus) || WEXITSTATUS(wstatus) != 0) {
    const int code = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1;
    return Internal("corpus generation failed (exit " + std::to_string(code) + "): cd " + work_dir +
                    " && " + python + " -m pathformer.cli corpus --n " + n_text + " --seed " +
                    seed_text + " --out " + out_dir + " --quiet --workers 1");
  }
  return Status::Ok();
}

TempDir::~TempDir() {
  if (path_.empty()) return;
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);  // best effort: a leftover temp dir is harmless
}

Status TempDir::Create(const std::string& prefix) {
  const char* tmp = std::getenv("TMPDIR");
  std::string templ = std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/" + prefix + "XXXXXX";
  std::vector<char> buf(templ.begin(), templ.end());
  buf.push_back('\0');
  if (mkdtemp(buf.data()) == nullptr) {
    return Internal("cannot create a temporary directory " + templ + ": " + std::strerror(errno));
  }
  path_ = buf.data();
  return Status::Ok();
}

namespace {

// id.dump() -> gripper action per waypoint ("" for none), from trajectories.jsonl.
Status ReadActions(const std::string& path, std::map<std::string, std::vector<std::string>>* out) {
  std::ifstream in(path);
  if (!in) return NotFound(path + " cannot be read");
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const nlohmann::json r = nlohmann::json::parse(line, nullptr, false);
    if (r.is_discarded() || !r.is_object() || !r.contains("id") || !r.contains("waypoints") ||
        !r["waypoints"].is_array()) {
      return InvalidArgument(path + ":" + std::to_string(line_no) + ": no id / waypoints");
    }
    std::vector<std::string> actions;
    for (const auto& w : r["waypoints"]) {
      std::string a;
      if (w.is_object() && w.contains("action")) {
        if (!w["action"].is_string()) return InvalidArgument(path + ":" + std::to_string(line_no) + ": action is not a string");
        a = w["action"].get<std::string>();
        if (a != "grasp" && a != "release") {
          return InvalidArgument(path + ":" + std::to_string(line_no) + ": unknown action '" + a + "'");
        }
      }
      actions.push_back(a);
    }
    (*out)[r["id"].dump()] = std::move(actions);
  }
  return Status::Ok();
}

}  // namespace

Status LoadWorkload(const std::string& dir, Workload* w) {
  *w = Workload();
  Status s = LoadEvalCorpus(dir, "all", &w->corpus);
  if (!s.ok()) return s;
  const LatticeSpec& L = w->corpus.lattice;
  if (w->corpus.trajectories.empty()) return InvalidArgument("corpus " + dir + " has no trajectories");

  NpyBytes occ;
  s = ReadNpzMember(dir + "/scenes.npz", "occupied.npy", &occ);
  if (!s.ok()) return s;
  if (occ.shape.size() != 4 || occ.shape[0] != static_cast<std::int64_t>(w->corpus.free.size()) ||
      occ.shape[1] != L.sx() || occ.shape[2] != L.sy() || occ.shape[3] != L.sz()) {
    return InvalidArgument(dir + "/scenes.npz: occupied.npy does not match free.npy's shape");
  }
  // Map frame = base frame shifted by half a cell: voxel k spans [k res, (k+1) res) in the map,
  // i.e. cell k's cube res * k +- res / 2 in the base frame (the OccupancyMap convention).
  const double res = L.resolution_m;
  w->T_base_map.translation() = Eigen::Vector3d::Constant(-0.5 * res);
  const std::size_t cells = static_cast<std::size_t>(L.num_cells());
  for (std::int64_t sc = 0; sc < occ.shape[0]; ++sc) {
    auto tree = std::make_shared<octomap::OcTree>(res);
    for (std::size_t f = 0; f < cells; ++f) {
      if (occ.data[sc * cells + f] == 0) continue;
      const Cell c = L.unflat(static_cast<int>(f));
      tree->updateNode(octomap::point3d(static_cast<float>(res * c[0] + 0.5 * res),
                                        static_cast<float>(res * c[1] + 0.5 * res),
                                        static_cast<float>(res * c[2] + 0.5 * res)),
                       true);
    }
    tree->updateInnerOccupancy();
    w->trees.push_back(std::move(tree));
  }

  std::map<std::string, std::vector<std::string>> actions;
  s = ReadActions(dir + "/trajectories.jsonl", &actions);
  if (!s.ok()) return s;
  for (const CorpusTrajectory& t : w->corpus.trajectories) {
    TaskRequest r;
    r.task_type = t.task;
    r.task_id = pathformer::TaskId(t.task);
    if (r.task_id < 0) return InvalidArgument("trajectory " + t.id.dump() + ": unknown task '" + t.task + "'");
    const auto it = actions.find(t.id.dump());
    if (it == actions.end() || it->second.size() != t.waypoints.size()) {
      return InvalidArgument("trajectory " + t.id.dump() + ": waypoints do not match trajectories.jsonl");
    }
    for (std::size_t k = 0; k < t.waypoints.size(); ++k) {
      Waypoint wp;
      wp.cell = t.waypoints[k].cell;
      wp.phase = PhaseId(t.waypoints[k].phase);
      if (wp.phase < 0) {
        return InvalidArgument("trajectory " + t.id.dump() + ": unknown phase '" + t.waypoints[k].phase + "'");
      }
      wp.action = it->second[k];
      r.waypoints.push_back(wp);
    }
    w->requests.push_back(std::move(r));
  }
  return Status::Ok();
}

LatticeRequest ToLatticeRequest(const Workload& w, int i) {
  const CorpusTrajectory& t = w.corpus.trajectories[i];
  const TaskRequest& r = w.requests[i];
  LatticeRequest out;
  out.start = t.start;
  out.task = r.task_id;
  for (const Waypoint& wp : r.waypoints) {
    out.waypoints.push_back(wp.cell);
    out.phases.push_back(wp.phase);
  }
  return out;
}

}  // namespace pathformer::bench
