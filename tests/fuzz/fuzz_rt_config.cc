// The daemon's YAML loaders (cpp/apps/rt/rt_config.cc, linked as is): config/daemon.yaml and
// config/lcm_channels.yaml as an operator might mistype them. They read a path, so each input is
// written to a private temporary file first. The first byte chooses the loader.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "rt_config.h"

namespace {

// In memory (/dev/shm, a tmpfs) where there is one: a file on /tmp costs a block-device write per
// input, which made this target run at a few dozen inputs a second on a busy disk.
std::string TempPath() {
  static std::string path = [] {
    const bool shm = access("/dev/shm", W_OK) == 0;
    std::string s = std::string(shm ? "/dev/shm" : "/tmp") + "/pathformer_fuzz_rt_config_XXXXXX";
    char* tmpl = s.data();
    const int fd = mkstemp(tmpl);
    if (fd < 0) std::abort();
    close(fd);
    return s;
  }();
  static const int registered = std::atexit([] { unlink(path.c_str()); });
  (void)registered;
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string path = TempPath();
  FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) std::abort();
  std::fwrite(data + 1, 1, size - 1, f);
  std::fclose(f);
  pathformer::Status s;
  if (data[0] & 1) {
    pathformer::rt::ChannelsConfig c;
    s = pathformer::rt::LoadChannelsConfig(path, &c);
  } else {
    pathformer::rt::DaemonConfig c;
    s = pathformer::rt::LoadDaemonConfig(path, &c);
  }
  if (!s.ok() && s.message().empty()) std::abort();
  return 0;
}
