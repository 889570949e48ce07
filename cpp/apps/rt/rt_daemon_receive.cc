// The receive thread's handlers: every message is decoded and validated (a malformed one is
// counted, logged and answered with a rejected status), sensor streams update their latest-value
// slot, task requests enter the bounded request queue (preemption, overflow -> rejected), e-stop
// drops the queue. Also the status publisher and the locked readers of the latest values.
#include "rt_daemon.h"

#include <algorithm>
#include <mutex>

#include "log.h"
#include "pathformer/kinematics/robot_model.h"

namespace pathformer::rt {

void Daemon::Malformed(const char* channel, const Status& s) {
  counters_.malformed++;
  LogLine("warn", "malformed").kv("channel", channel).str("error", s.message());
  PublishStatus(0, Result::kRejected, std::string("malformed ") + channel + ": " + s.message(), "dropped");
}

void Daemon::OnJointState(const uint8_t* data, size_t size) {
  JointStateMsg js;
  Status s = DecodeJointState(data, size, &js);
  if (s.ok() && !model_->WithinLimits(js.q, -0.02)) s = OutOfRange("joint_state_t: position outside the URDF limits");
  if (!s.ok()) return Malformed("joint_state", s);
  std::lock_guard<std::mutex> lock(m_);
  js_ = js;
  have_js_ = true;
  // Age from LCM's socket timestamp, not from when this thread got to the message: a backlog in
  // the receive thread must not hide a dead publisher.
  const int64_t backlog_us = std::clamp<int64_t>(NowUtime() - last_recv_utime_, 0, 1000000);
  js_steady_us_ = SteadyUs() - backlog_us;
  js_steady_atomic_us_ = js_steady_us_;
  if (stale_) ++fresh_states_;
}

void Daemon::OnDepth(const uint8_t* data, size_t size) {
  auto msg = std::make_unique<DepthMsg>();
  Status s = DecodeDepth(data, size, msg.get());
  if (!s.ok()) return Malformed("depth_frame", s);
  std::lock_guard<std::mutex> lock(m_);
  if (depth_pending_) counters_.depth_dropped++;
  depth_pending_ = std::move(msg);  // only the newest frame waits: bounded memory
  depth_cv_.notify_one();
}

void Daemon::OnDetections(const uint8_t* data, size_t size) {
  std::vector<DetectionMsg> d;
  Status s = DecodeDetections(data, size, &d);
  if (!s.ok()) return Malformed("detections", s);
  std::lock_guard<std::mutex> lock(m_);
  dets_ = std::move(d);
}

void Daemon::OnTask(const uint8_t* data, size_t size) {
  if (!gate_->SizeOk(size)) {
    counters_.rejected++;
    if (gate_->ReportRejection()) {
      gate_->JournalRefused(cfg_.channels.task_request, "oversized", 0);
      PublishStatus(0, Result::kRejected, "task_request of " + std::to_string(size) + " bytes refused (oversized)", "");
    }
    return;
  }
  TaskMsg t;
  Status s = DecodeTask(data, size, &t);
  if (s.ok() && static_cast<int>(t.instruction.size()) > cfg_.daemon.max_instruction_bytes) {
    s = InvalidArgument("instruction longer than " + std::to_string(cfg_.daemon.max_instruction_bytes) + " bytes");
  }
  if (!s.ok()) {
    counters_.rejected++;
    counters_.malformed++;
    LogLine("warn", "task_rejected").str("error", s.message());
    PublishStatus(0, Result::kRejected, "malformed task_request: " + s.message(), "");
    return;
  }
  {
    std::string why;
    if (!gate_->AdmitTask(t, data, size, &why)) {
      counters_.rejected++;
      if (gate_->ReportRejection()) {
        LogLine("warn", "task_refused").kv("request", t.request_id).str("why", why).str("key_id", t.auth.key_id.substr(0, 64));
        PublishStatus(t.request_id, Result::kRejected, why, "");
      }
      return;
    }
  }
  gate_->JournalReceived(t);
  t.preempt = t.preempt || cfg_.daemon.preempt_by_default;
  std::string reject;
  std::vector<int64_t> dropped;  // queued requests pushed out by a preempting one
  {
    std::lock_guard<std::mutex> lock(m_);
    if (estop_) {
      reject = "e-stop engaged (send clear first)";
    } else if (t.preempt) {
      // A preempting request goes first, but the queue stays bounded (a flood of --preempt
      // requests must not grow it): the newest queued ones make room.
      while (!queue_.empty() && static_cast<int>(queue_.size()) >= cfg_.daemon.request_queue_length) {
        dropped.push_back(queue_.back().request_id);
        queue_.pop_back();
      }
      queue_.push_front(t);
      if (current_request_ != 0) preempt_ = true;
    } else if (static_cast<int>(queue_.size()) >= cfg_.daemon.request_queue_length &&
               (current_request_ != 0 || !queue_.empty())) {
      reject = "busy: request queue full (" + std::to_string(queue_.size()) + ")";
    } else {
      queue_.push_back(t);
    }
  }
  for (const int64_t rid : dropped) {
    counters_.rejected++;
    PublishStatus(rid, Result::kRejected, "dropped from the full request queue by a preempting request", "");
  }
  if (!reject.empty()) {
    counters_.rejected++;
    PublishStatus(t.request_id, Result::kRejected, reject, "");
    return;
  }
  counters_.queued++;
  PublishStatus(t.request_id, Result::kPending, "", "queued");  // before the worker can pick it up (journal order)
  cv_.notify_all();
}

void Daemon::OnEStop(const uint8_t* data, size_t size) {
  EStopMsg e;
  Status s = gate_->SizeOk(size) ? DecodeEStop(data, size, &e) : InvalidArgument("estop_t: oversized");
  if (!s.ok()) return Malformed("estop", s);
  std::string why;
  if (!gate_->AdmitEStop(e, data, size, &why)) {  // a clear without a valid signature
    if (gate_->ReportRejection()) {
      LogLine("warn", "estop_clear_refused").str("why", why).str("source", e.source.substr(0, 64));
      gate_->JournalRefused(cfg_.channels.estop, why, 0);
      PublishStatus(last_request_, Result::kPending, "", "estop clear refused: " + why);
    }
    return;
  }
  std::deque<TaskMsg> dropped;
  {
    std::lock_guard<std::mutex> lock(m_);
    if (e.engage) dropped.swap(queue_);
    estop_ = e.engage;
  }
  LogLine("warn", e.engage ? "estop_engaged" : "estop_cleared").str("source", e.source);
  for (const TaskMsg& t : dropped) PublishStatus(t.request_id, Result::kFailed, "e-stop engaged", "");
  PublishStatus(last_request_, Result::kPending, "", e.engage ? "estop engaged" : "estop cleared");
  cv_.notify_all();
}

// ------------------------------------------------------------------------------ status

State Daemon::EffectiveState() const {
  if (estop_) return State::kStoppedEstop;
  if (stale_) return State::kStoppedStale;
  std::lock_guard<std::mutex> lock(m_);
  return worker_state_;
}

void Daemon::PublishStatus(int64_t request_id, Result result, const std::string& error, const std::string& log) {
  if (gate_) gate_->JournalStatus(request_id, result, error, log);
  StatusOut st;
  st.state = EffectiveState();
  st.request_id = request_id;
  st.result = result;
  st.error_message = error;
  st.log = log;
  std::vector<uint8_t> bytes;
  if (EncodeStatus(st, &bytes).ok()) bus_.Publish(cfg_.channels.status, bytes);
}

Daemon::MapSnapshot Daemon::Snapshot() const {
  std::lock_guard<std::mutex> lock(m_);
  return snapshot_;
}

bool Daemon::JointState(JointStateMsg* js, double* age_s) const {
  std::lock_guard<std::mutex> lock(m_);
  if (!have_js_) return false;
  *js = js_;
  if (age_s != nullptr) *age_s = (SteadyUs() - js_steady_us_) * 1e-6;
  return true;
}

}  // namespace pathformer::rt
