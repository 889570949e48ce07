// The daemon's gate for what may move the arm, and its record of every request:
//   - authentication (docs/security.md): task requests and e-stop clears must carry a valid
//     auth_t from a key of auth.command_senders (AuthVerifier: counters per key, replay window);
//     an engaging e-stop is admitted from anyone; messages over kMaxCommandBytes are refused
//     before decoding ("oversized"). Every outcome is counted (AuthSummary, in the heartbeat);
//   - the daemon's own signature on its joint commands (auth.daemon_key);
//   - the request journal (journal.h): the status transitions of every admitted request.
// Keys and journal are opened by Create: a missing, malformed or group/world-readable key file,
// or a journal in use by another daemon, is an error and the daemon refuses to start.
//
// Threads: Admit* on the receive thread; servo_signer() on the worker thread only; the rest
// (Journal*, AuthSummary, ReportRejection) from any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "journal.h"
#include "rt_config.h"
#include "wire.h"

namespace pathformer::rt {

class CommandGate {
 public:
  static Status Create(const ChannelsConfig& channels, const DaemonConfig& daemon, std::unique_ptr<CommandGate>* out);

  // True: the request may be acted on. False: *why says why (counted).
  bool AdmitTask(const TaskMsg& t, const uint8_t* data, size_t size, std::string* why);
  bool AdmitEStop(const EStopMsg& e, const uint8_t* data, size_t size, std::string* why);
  // Before decoding: false (counted as oversized) when size > kMaxCommandBytes.
  bool SizeOk(size_t size);

  AuthSigner* servo_signer() { return servo_signer_.get(); }

  // "accepted=N unauthenticated=N unknown_key=N bad_tag=N stale=N replayed=N oversized=N".
  std::string AuthSummary() const;
  // Rate limit of rejection statuses and journal records for refused messages (a flood of forged
  // messages must not flood the bus or fill the disk): true at most 20 times per second.
  bool ReportRejection();

  // Journal: the request's status transition (queued, planning, executing, ok -> executed,
  // failed, rejected); heartbeats and other logs are not recorded.
  void JournalStatus(int64_t request_id, Result result, const std::string& error, const std::string& log);
  void JournalReceived(const TaskMsg& t);
  void JournalRefused(const std::string& channel, const std::string& why, int64_t claimed_request_id);
  const std::vector<int64_t>& interrupted() const { return journal_.interrupted(); }
  const std::string& journal_path() const { return journal_.path(); }

 private:
  CommandGate() = default;
  AuthReason Check(const AuthFields& auth, const uint8_t* data, size_t size, const std::string& channel);

  std::string task_channel_, estop_channel_;
  mutable std::mutex m_;                     // verifier_ (receive thread) vs AuthSummary (heartbeat)
  std::unique_ptr<AuthVerifier> verifier_;
  std::unique_ptr<AuthSigner> servo_signer_;
  std::atomic<uint64_t> oversized_{0};
  Journal journal_;
  std::mutex rate_m_;
  std::chrono::steady_clock::time_point window_start_{};
  int reports_in_window_ = 0;
  std::mutex jm_;
  std::map<int64_t, std::chrono::steady_clock::time_point> received_at_;  // for durations; bounded
};

}  // namespace pathformer::rt
