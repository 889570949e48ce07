// pathformer_rt: the PathFormer runtime daemon (see rt_daemon.h).
//
//   pathformer_rt [--config config/pathformer_rt.yaml] [--channels config/lcm_channels.yaml]
//                 [--model PATH] [--urdf PATH] [--extrinsics PATH] [--camera-serial S] [--omega PATH]
//                 [--lcm-url URL] [--oracle-detections] [--dump-config]
//   --oracle-detections: objects from detections_t (the twin's ground truth) instead of the
//                        daemon's own perception of the depth frames
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>

#include "log.h"
#include "rt_config.h"
#include "rt_daemon.h"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

int Usage(const char* why) {
  std::fprintf(stderr,
               "pathformer_rt: %s\nusage: pathformer_rt [--config FILE] [--channels FILE] [--model FILE] "
               "[--urdf FILE] [--extrinsics FILE] [--camera-serial S] [--omega FILE] [--lcm-url URL] [--oracle-detections] [--dump-config]\n",
               why);
  return 2;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace pathformer::rt;
  RtConfig cfg;
  cfg.daemon_path = DefaultConfigPath("pathformer_rt.yaml");
  cfg.channels_path = DefaultConfigPath("lcm_channels.yaml");
  if (const char* e = std::getenv("PATHFORMER_LCM_CONFIG")) cfg.channels_path = e;
  std::string model, urdf, extrinsics, camera_serial, omega, url;
  bool dump = false, oracle = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    bool ok = true;
    if (a == "--config") ok = value(&cfg.daemon_path);
    else if (a == "--channels") ok = value(&cfg.channels_path);
    else if (a == "--model") ok = value(&model);
    else if (a == "--urdf") ok = value(&urdf);
    else if (a == "--extrinsics") ok = value(&extrinsics);
    else if (a == "--camera-serial") ok = value(&camera_serial);
    else if (a == "--omega") ok = value(&omega);
    else if (a == "--lcm-url") ok = value(&url);
    else if (a == "--dump-config") dump = true;
    else if (a == "--oracle-detections") oracle = true;
    else if (a == "-h" || a == "--help") return Usage("help"), 0;
    else return Usage(("unknown argument " + a).c_str());
    if (!ok) return Usage((a + " needs a value").c_str());
  }
  pathformer::Status s = LoadDaemonConfig(cfg.daemon_path, &cfg.daemon);
  if (s.ok()) s = LoadChannelsConfig(cfg.channels_path, &cfg.channels);
  if (!s.ok()) {
    std::fprintf(stderr, "pathformer_rt: %s\n", s.ToString().c_str());
    return 2;
  }
  if (!model.empty()) cfg.daemon.model = model;
  if (!urdf.empty()) cfg.daemon.urdf = urdf;
  if (!extrinsics.empty()) cfg.daemon.extrinsics = extrinsics;
  if (!camera_serial.empty()) cfg.daemon.camera_serial = camera_serial;
  if (!omega.empty()) cfg.daemon.omega_path = omega;
  if (!url.empty()) cfg.channels.lcm_url = url;
  if (oracle) cfg.daemon.oracle_detections = true;
  if (dump) {
    std::fputs(DumpConfig(cfg).c_str(), stdout);
    return 0;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGPIPE, SIG_IGN);
  Daemon daemon;
  s = daemon.Init(cfg);
  if (!s.ok()) {
    LogLine("error", "init_failed").str("error", s.ToString());
    return 1;
  }
  return daemon.Run(&g_stop);
}
