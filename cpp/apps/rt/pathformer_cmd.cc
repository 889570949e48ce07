// pathformer_cmd: talk to pathformer_rt over LCM and wait for the answer.
//
//   pathformer_cmd reach X Y Z            (millimetres, base frame)
//   pathformer_cmd task "pick cube > place in bin"
//   pathformer_cmd estop | clear | status | watch
//   pathformer_cmd history [N]             (the daemon's request journal: the last N records, default 20)
// Options: --timeout S (default 60), --channels FILE, --lcm-url URL, --preempt, the decoder: --wide-beam
//          (the default: the runtime's, docs/decoding.md), --greedy, --beam W,
//          --key-id ID (default cmd: signs tasks and clears with <key dir>/ID.key), --key-dir DIR,
//          --journal FILE (history; default: the daemon's, see config/pathformer_rt.yaml).
// Tasks and clears are signed (docs/security.md); an e-stop is sent signed too, though the
// daemon honours it from anyone.
// Exit status: 0 on success, 1 when the request failed / was rejected / timed out (the reason is
// printed), 2 for usage errors.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "journal.h"
#include "lcm_bus.h"
#include "pathformer/security/key_file.h"
#include "rt_config.h"
#include "wire.h"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

int Usage(const std::string& why) {
  std::fprintf(stderr,
               "pathformer_cmd: %s\nusage: pathformer_cmd [--timeout S] [--channels FILE] [--lcm-url URL] "
               "[--wide-beam | --greedy | --beam W] [--preempt] [--key-id ID] [--key-dir DIR] [--journal FILE]\n"
               "       reach X Y Z | task TEXT | estop | clear | status | watch | history [N]\n",
               why.c_str());
  return 2;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace pathformer::rt;
  double timeout_s = 60.0;
  std::string channels_path = DefaultConfigPath("lcm_channels.yaml"), url;
  if (const char* e = std::getenv("PATHFORMER_LCM_CONFIG")) channels_path = e;
  int beam = 0;
  bool preempt = false;
  bool greedy = false, wide_flag = false;
  std::string key_id = "cmd", key_dir, journal_path;
  std::vector<std::string> args;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--timeout" || a == "--channels" || a == "--lcm-url" || a == "--beam" || a == "--key-id" ||
         a == "--key-dir" || a == "--journal") && i + 1 >= argc) {
      return Usage(a + " needs a value");
    }
    if (a == "--timeout") timeout_s = std::atof(argv[++i]);
    else if (a == "--channels") channels_path = argv[++i];
    else if (a == "--lcm-url") url = argv[++i];
    else if (a == "--beam") beam = std::atoi(argv[++i]);
    else if (a == "--preempt") preempt = true;
    else if (a == "--wide-beam") wide_flag = true;
    else if (a == "--greedy") greedy = true;
    else if (a == "--key-id") key_id = argv[++i];
    else if (a == "--key-dir") key_dir = argv[++i];
    else if (a == "--journal") journal_path = argv[++i];
    else args.push_back(a);
  }
  if (args.empty()) return Usage("no command");
  if (args[0] == "history") {
    int n = 20;
    if (args.size() > 2 || (args.size() == 2 && (n = std::atoi(args[1].c_str())) <= 0)) return Usage("history [N > 0]");
    if (journal_path.empty()) {
      DaemonConfig d;
      pathformer::Status ds = LoadDaemonConfig(DefaultConfigPath("pathformer_rt.yaml"), &d);
      if (!ds.ok()) return Usage(ds.ToString());
      journal_path = JournalPath(d);
    }
    return PrintHistory(journal_path, n, stdout);
  }
  ChannelsConfig ch;
  pathformer::Status s = LoadChannelsConfig(channels_path, &ch);
  if (!s.ok()) return Usage(s.ToString());
  if (!url.empty()) ch.lcm_url = url;

  const std::string cmd = args[0];
  // The signing key: refused (exit 1, the reason printed) when missing, malformed or readable by others.
  std::unique_ptr<pathformer::AuthSigner> signer;
  if (cmd != "status" && cmd != "watch") {
    pathformer::AuthKey key;
    pathformer::Status ks = pathformer::LoadKeyFile(pathformer::KeyPath(pathformer::KeyDir(key_dir.empty() ? ch.key_dir : key_dir), key_id), &key);
    if (!ks.ok()) {
      std::fprintf(stderr, "pathformer_cmd: %s\n", ks.message().c_str());
      return 1;
    }
    signer = std::make_unique<pathformer::AuthSigner>(key);
  }
  TaskMsg task;
  task.request_id = (NowUtime() & ((int64_t(1) << 40) - 1)) * 16 + (std::rand() & 15) + 1;
  task.beam = beam > 0;
  task.beam_width = beam > 0 ? beam : 1;
  if (int(wide_flag) + int(greedy) + int(beam > 0) > 1) return Usage("--wide-beam, --greedy and --beam are exclusive");
  task.wide_beam = !greedy && beam <= 0;  // the wide beam unless another decoder is asked for
  task.preempt = preempt;
  bool is_task = false;
  if (cmd == "reach") {
    if (args.size() != 4) return Usage("reach X Y Z (mm)");
    char* end = nullptr;
    for (int a = 0; a < 3; ++a) {
      task.target_mm[a] = std::strtod(args[1 + a].c_str(), &end);
      if (end == args[1 + a].c_str() || *end != '\0') return Usage("reach: '" + args[1 + a] + "' is not a number");
    }
    task.primitive = kPrimReach;
    is_task = true;
  } else if (cmd == "task") {
    if (args.size() != 2) return Usage("task \"TEXT\"");
    task.primitive = kPrimParse;
    task.instruction = args[1];
    is_task = true;
  } else if (cmd != "estop" && cmd != "clear" && cmd != "status" && cmd != "watch") {
    return Usage("unknown command " + cmd);
  }

  LcmBus bus;
  if (!(s = bus.Open(ch.lcm_url)).ok()) {
    std::fprintf(stderr, "pathformer_cmd: %s\n", s.ToString().c_str());
    return 1;
  }
  std::mutex m;
  std::condition_variable cv;
  int exit_code = -1;
  std::string final_line;
  const bool watch = cmd == "watch";
  bus.Subscribe(ch.status, 256, [&](const uint8_t* d, size_t n, int64_t) {
    StatusOut st;
    if (!DecodeStatus(d, n, &st).ok()) return;
    char line[512];
    std::snprintf(line, sizeof(line), "status state=%s request=%lld result=%s error=\"%s\" log=\"%s\"",
                  StateName(st.state), static_cast<long long>(st.request_id), ResultName(st.result),
                  st.error_message.c_str(), st.log.c_str());
    std::lock_guard<std::mutex> lock(m);
    if (watch) {
      std::printf("%s\n", line);
      std::fflush(stdout);
      return;
    }
    if (exit_code >= 0) return;
    if (is_task) {
      if (st.request_id != task.request_id) return;
      std::printf("%s\n", line);
      std::fflush(stdout);
      if (st.result == Result::kOk) exit_code = 0;
      else if (st.result == Result::kFailed || st.result == Result::kRejected) exit_code = 1;
      else return;
    } else if (cmd == "estop") {
      if (st.state != State::kStoppedEstop) return;
      exit_code = 0;
    } else if (cmd == "clear") {
      if (st.state == State::kStoppedEstop) return;
      exit_code = 0;
    } else {
      exit_code = 0;
    }
    final_line = line;
    cv.notify_all();
  });
  bus.Subscribe(ch.plan, 16, [&](const uint8_t* d, size_t n, int64_t) {
    PlanOut p;
    if (!DecodePlan(d, n, &p).ok()) return;
    if (!watch && p.request_id != task.request_id) return;
    std::lock_guard<std::mutex> lock(m);
    // The final status stays the last line (scripts read it): the bus dispatches channels in no
    // fixed order, so a plan can be handed over after the final status (a dry run publishes both
    // at once).
    if (!watch && exit_code >= 0) return;
    std::printf("plan request=%lld cells=%zu waypoints=%zu used_fallback=%d\n", static_cast<long long>(p.request_id),
                p.cells.size(), p.waypoints_m.size(), p.used_fallback ? 1 : 0);
    std::fflush(stdout);
  });
  bus.Start();
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  std::vector<uint8_t> bytes;
  if (is_task) {
    s = EncodeTask(task, signer.get(), ch.task_request, &bytes);
    if (s.ok()) s = bus.Publish(ch.task_request, bytes);
  } else if (cmd == "estop" || cmd == "clear") {
    EStopMsg e;
    e.engage = cmd == "estop";
    e.source = "pathformer_cmd";
    s = EncodeEStop(e, signer.get(), ch.estop, &bytes);
    if (s.ok()) s = bus.Publish(ch.estop, bytes);
  }
  if (!s.ok()) {
    std::fprintf(stderr, "pathformer_cmd: %s\n", s.ToString().c_str());
    return 1;
  }
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(timeout_s));
  std::unique_lock<std::mutex> lock(m);
  while (exit_code < 0 && !g_stop && std::chrono::steady_clock::now() < deadline) {
    cv.wait_for(lock, std::chrono::milliseconds(50));
  }
  lock.unlock();
  bus.Stop();
  if (watch) return 0;
  if (exit_code < 0) {
    std::fprintf(stderr, "pathformer_cmd: timeout after %.1f s waiting for the daemon (%s)\n", timeout_s,
                 is_task ? "no final status for the request" : "no status");
    return 1;
  }
  if (!is_task) std::printf("%s\n", final_line.c_str());
  if (exit_code != 0) std::fprintf(stderr, "pathformer_cmd: %s\n", final_line.c_str());
  return exit_code;
}
