// The daemon's request journal: one JSON object per line, appended and written through (one
// write(2) per record on an O_APPEND descriptor), so every record written before a crash, even a
// SIGKILL, is in the file. Records:
//   {"utime": <us since epoch>, "request_id": N, "event": E, "reason": "...", ...extra}
// with E one of: received, queued, planned, executing (non-terminal), executed, rejected, failed,
// interrupted (terminal), and "daemon_start" (request_id 0). Invariants: a request's records are
// in time order; every request the daemon has seen ends in a terminal record, either written by
// the daemon or, after a crash, written as "interrupted" by the next daemon at Open (which never
// resumes the motion: the journal only reports).
#pragma once

#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pathformer/common/status.h"
#include "rt_config.h"

namespace pathformer::rt {

// d.journal if set, else <cache dir>/journal.jsonl.
std::string JournalPath(const DaemonConfig& d);

class Journal {
 public:
  struct Config {
    // At Open a journal larger than this is renamed to <path>.1 (after the interrupted scan),
    // so the file stays bounded (one older generation is kept).
    int64_t max_bytes = 64ll << 20;
  };
  Journal() = default;
  ~Journal();
  Journal(const Journal&) = delete;
  Journal& operator=(const Journal&) = delete;

  // Opens (creates, mode 0600, its directory 0700) and scans the journal: every request whose last
  // record is non-terminal is appended as "interrupted" and listed in interrupted().
  Status Open(const std::string& path, Config config);
  Status Open(const std::string& path) { return Open(path, Config()); }
  // One record; thread-safe. `extra` (an object or null) is merged into the record.
  Status Append(int64_t request_id, const std::string& event, const std::string& reason,
                const nlohmann::json& extra = nullptr);
  const std::vector<int64_t>& interrupted() const { return interrupted_; }
  int torn_lines() const { return torn_lines_; }  // unparsable lines met at Open (a crash mid-write)
  const std::string& path() const { return path_; }
  bool is_open() const { return fd_ >= 0; }

  static bool Terminal(const std::string& event);

 private:
  std::mutex m_;
  int fd_ = -1;
  std::string path_;
  std::vector<int64_t> interrupted_;
  int torn_lines_ = 0;
};

// `pathformer_cmd history`: the last n records, one line each. Returns a process exit code.
int PrintHistory(const std::string& path, int n, FILE* out);

}  // namespace pathformer::rt
