#include "journal.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <fstream>
#include <map>

#include "wire.h"

namespace pathformer::rt {

std::string JournalPath(const DaemonConfig& d) {
  if (!d.journal.empty()) return d.journal;
  return ResolveCacheDir(d) + "/journal.jsonl";
}

Journal::~Journal() {
  if (fd_ >= 0) ::close(fd_);
}

bool Journal::Terminal(const std::string& e) {
  return e == "executed" || e == "rejected" || e == "failed" || e == "interrupted";
}

namespace {
// Opens path for appending (0600) and takes the one-daemon-per-journal lock; -1 and *error on failure.
int OpenLocked(const std::string& path, Status* error) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0600);
  if (fd < 0) {
    *error = FailedPrecondition("cannot open journal " + path + ": " + std::strerror(errno));
    return -1;
  }
  // A second daemon on the same journal would mark the first one's running requests interrupted.
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    *error = FailedPrecondition("journal " + path + " is in use by another pathformer_rt (one daemon per journal)");
    return -1;
  }
  return fd;
}
}  // namespace

Status Journal::Open(const std::string& path, Config config) {
  if (fd_ >= 0) return FailedPrecondition("journal already open");
  const size_t slash = path.rfind('/');
  if (slash != std::string::npos && slash > 0) {
    const std::string dir = path.substr(0, slash);
    for (size_t i = 1; i <= dir.size(); ++i) {
      if (i == dir.size() || dir[i] == '/') ::mkdir(dir.substr(0, i).c_str(), 0700);
    }
  }
  Status err;
  int fd = OpenLocked(path, &err);
  if (fd < 0) return err;
  // Scan (under the lock): the last event of every request.
  std::map<int64_t, std::string> last;
  {
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      const nlohmann::json j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
      if (!j.is_object() || !j.contains("request_id") || !j["request_id"].is_number_integer() ||
          !j.contains("event") || !j["event"].is_string()) {
        ++torn_lines_;
        continue;
      }
      const int64_t rid = j["request_id"].get<int64_t>();
      if (rid > 0) last[rid] = j["event"].get<std::string>();
    }
  }
  struct stat st {};
  if (::fstat(fd, &st) == 0 && st.st_size > config.max_bytes) {
    // Keep one older generation; the interrupted records below go into the fresh file.
    ::rename(path.c_str(), (path + ".1").c_str());
    ::close(fd);
    if ((fd = OpenLocked(path, &err)) < 0) return err;
  }
  // A record torn by a crash mid-write has no newline: end it, so the next record starts a line.
  if (::fstat(fd, &st) == 0 && st.st_size > 0) {
    char c = '\n';
    const int rfd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (rfd >= 0) {
      if (::pread(rfd, &c, 1, st.st_size - 1) != 1) c = '\n';
      ::close(rfd);
    }
    if (c != '\n' && ::write(fd, "\n", 1) != 1) {
      ::close(fd);
      return Internal("journal " + path + ": cannot end a torn record");
    }
  }
  fd_ = fd;
  path_ = path;
  for (const auto& [rid, event] : last) {
    if (Terminal(event)) continue;
    interrupted_.push_back(rid);
    Status s = Append(rid, "interrupted", "daemon stopped while the request was " + event + " (not resumed)",
                      nlohmann::json{{"was", event}});
    if (!s.ok()) return s;
  }
  return Status::Ok();
}

Status Journal::Append(int64_t request_id, const std::string& event, const std::string& reason,
                       const nlohmann::json& extra) {
  nlohmann::json j = {{"utime", NowUtime()}, {"request_id", request_id}, {"event", event}, {"reason", reason}};
  if (extra.is_object()) {
    for (auto it = extra.begin(); it != extra.end(); ++it) j[it.key()] = it.value();
  }
  // dump(-1, ' ', false, replace): invalid UTF-8 in a reason cannot throw.
  const std::string line = j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
  std::lock_guard<std::mutex> lock(m_);
  if (fd_ < 0) return FailedPrecondition("journal not open");
  // One write per record on O_APPEND: the record is in the kernel (and survives the process)
  // when write returns; concurrent writers cannot interleave inside a line.
  const ssize_t n = ::write(fd_, line.data(), line.size());
  if (n != static_cast<ssize_t>(line.size())) return Internal("journal write failed: " + std::string(std::strerror(errno)));
  return Status::Ok();
}

int PrintHistory(const std::string& path, int n, FILE* out) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "pathformer_cmd: no journal at %s\n", path.c_str());
    return 1;
  }
  std::deque<std::string> tail;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    tail.push_back(line);
    if (static_cast<int>(tail.size()) > n) tail.pop_front();
  }
  for (const std::string& l : tail) {
    const nlohmann::json j = nlohmann::json::parse(l, nullptr, false);
    if (!j.is_object()) {
      std::fprintf(out, "(torn record) %s\n", l.substr(0, 120).c_str());
      continue;
    }
    const time_t secs = static_cast<time_t>(j.value("utime", int64_t(0)) / 1000000);
    char when[32] = "?";
    struct tm tmv {};
    if (gmtime_r(&secs, &tmv) != nullptr) std::strftime(when, sizeof(when), "%Y-%m-%dT%H:%M:%SZ", &tmv);
    std::string rest;
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (it.key() == "utime" || it.key() == "request_id" || it.key() == "event" || it.key() == "reason") continue;
      rest += " " + it.key() + "=" + it.value().dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    }
    const std::string reason = j.value("reason", std::string());
    std::fprintf(out, "%s request=%lld %s%s%s\n", when, static_cast<long long>(j.value("request_id", int64_t(0))),
                 j.value("event", std::string("?")).c_str(), reason.empty() ? "" : (" reason=\"" + reason + "\"").c_str(),
                 rest.c_str());
  }
  return 0;
}

}  // namespace pathformer::rt
