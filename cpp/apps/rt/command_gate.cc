#include "command_gate.h"

#include "pathformer/security/key_file.h"

namespace pathformer::rt {
namespace {
constexpr size_t kMaxTracked = 4096;  // received_at_ entries (requests in flight), oldest evicted
constexpr int kReportsPerSecond = 20;
}  // namespace

Status CommandGate::Create(const ChannelsConfig& c, const DaemonConfig& d, std::unique_ptr<CommandGate>* out) {
  std::unique_ptr<CommandGate> g(new CommandGate());
  g->task_channel_ = c.task_request;
  g->estop_channel_ = c.estop;
  const std::string dir = KeyDir(c.key_dir);
  std::vector<AuthKey> trusted;
  Status s = LoadKeys(dir, c.command_senders, &trusted);
  if (!s.ok()) return Status(s.code(), "auth: " + s.message());
  AuthKey own;
  if (!(s = LoadKeyFile(KeyPath(dir, c.daemon_key), &own)).ok()) return Status(s.code(), "auth: " + s.message());
  AuthVerifier::Config vc;
  vc.window_us = static_cast<int64_t>(c.auth_window_ms * 1000.0);
  g->verifier_ = std::make_unique<AuthVerifier>(std::move(trusted), vc);
  g->servo_signer_ = std::make_unique<AuthSigner>(own);
  if (!(s = g->journal_.Open(JournalPath(d))).ok()) return s;
  *out = std::move(g);
  return Status::Ok();
}

bool CommandGate::SizeOk(size_t size) {
  if (size <= kMaxCommandBytes) return true;
  oversized_++;
  return false;
}

AuthReason CommandGate::Check(const AuthFields& auth, const uint8_t* data, size_t size, const std::string& channel) {
  std::lock_guard<std::mutex> lock(m_);
  return VerifyAuth(auth, data, size, channel, verifier_.get(), NowUtime());
}

bool CommandGate::AdmitTask(const TaskMsg& t, const uint8_t* data, size_t size, std::string* why) {
  const AuthReason r = Check(t.auth, data, size, task_channel_);
  if (r == AuthReason::kAccepted) return true;
  *why = std::string("auth: ") + AuthReasonName(r);
  return false;
}

bool CommandGate::AdmitEStop(const EStopMsg& e, const uint8_t* data, size_t size, std::string* why) {
  if (e.engage) return true;  // anyone may stop the arm
  const AuthReason r = Check(e.auth, data, size, estop_channel_);
  if (r == AuthReason::kAccepted) return true;
  *why = std::string("auth: ") + AuthReasonName(r) + " (an e-stop clear needs an authorised key)";
  return false;
}

std::string CommandGate::AuthSummary() const {
  std::lock_guard<std::mutex> lock(m_);
  return verifier_->Summary() + " oversized=" + std::to_string(oversized_.load());
}

bool CommandGate::ReportRejection() {
  std::lock_guard<std::mutex> lock(rate_m_);
  const auto now = std::chrono::steady_clock::now();
  if (now - window_start_ >= std::chrono::seconds(1)) {
    window_start_ = now;
    reports_in_window_ = 0;
  }
  return ++reports_in_window_ <= kReportsPerSecond;
}

void CommandGate::JournalReceived(const TaskMsg& t) {
  {
    std::lock_guard<std::mutex> lock(jm_);
    if (received_at_.size() >= kMaxTracked) received_at_.erase(received_at_.begin());
    received_at_[t.request_id] = std::chrono::steady_clock::now();
  }
  journal_.Append(t.request_id, "received", "",
                  nlohmann::json{{"key_id", t.auth.key_id},
                                 {"primitive", t.primitive},
                                 {"instruction", t.instruction.substr(0, 256)},
                                 {"target_mm", {t.target_mm.x(), t.target_mm.y(), t.target_mm.z()}},
                                 {"preempt", t.preempt}});
}

void CommandGate::JournalRefused(const std::string& channel, const std::string& why, int64_t claimed_request_id) {
  journal_.Append(0, "refused", why, nlohmann::json{{"channel", channel}, {"claimed_request_id", claimed_request_id},
                                                     {"auth", AuthSummary()}});
}

void CommandGate::JournalStatus(int64_t rid, Result result, const std::string& error, const std::string& log) {
  if (rid <= 0) return;
  std::string event;
  switch (result) {
    case Result::kOk: event = "executed"; break;
    case Result::kFailed: event = "failed"; break;
    case Result::kRejected: event = "rejected"; break;
    case Result::kPending:
      if (log == "queued") event = "queued";
      else if (log == "planning") event = "planning";
      else if (log.rfind("executing", 0) == 0) event = "executing";
      else if (log.rfind("re-grounding", 0) == 0) event = "replanning";
      else return;  // heartbeats, gripper and e-stop notes: not request transitions
      break;
  }
  double ms = -1.0;
  {
    std::lock_guard<std::mutex> lock(jm_);
    auto it = received_at_.find(rid);
    if (it != received_at_.end()) {
      ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - it->second).count();
      if (Journal::Terminal(event)) received_at_.erase(it);
    }
  }
  nlohmann::json extra = nlohmann::json::object();
  if (ms >= 0) extra["ms_since_received"] = static_cast<int64_t>(ms * 10) / 10.0;
  if (!log.empty() && event != "queued" && event != "planning") extra["log"] = log.substr(0, 256);
  journal_.Append(rid, event, error.substr(0, 512), extra);
}

}  // namespace pathformer::rt
