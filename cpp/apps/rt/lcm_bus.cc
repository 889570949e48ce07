#include "lcm_bus.h"

#include <lcm/lcm.h>

#include <chrono>
#include <memory>

namespace pathformer::rt {

LcmBus::~LcmBus() {
  Stop();
  if (lcm_ != nullptr) {
    for (auto& s : subs_) {
      if (s->sub != nullptr) lcm_unsubscribe(lcm_, s->sub);
    }
    lcm_destroy(lcm_);
  }
}

Status LcmBus::Open(const std::string& url) {
  if (lcm_ != nullptr) return FailedPrecondition("LCM already open");
  lcm_ = lcm_create(url.c_str());
  if (lcm_ == nullptr) return FailedPrecondition("cannot open LCM at '" + url + "' (is multicast routed on lo?)");
  return Status::Ok();
}

namespace {
void OnLcmMessage(const lcm_recv_buf_t* rb, const char* /*channel*/, void* user) {
  LcmBus::Deliver(user, static_cast<const uint8_t*>(rb->data), rb->data_size, rb->recv_utime);
}
}  // namespace

void LcmBus::Deliver(void* user, const uint8_t* data, size_t size, int64_t recv_utime) {
  // Only copies: the handlers run after the drain (Dispatch), so LCM's queue empties at memcpy speed.
  Sub* s = static_cast<Sub*>(user);
  s->bus->received_.fetch_add(1);
  s->received.fetch_add(1);
  if (s->delivery == Delivery::kLatest) {
    if (s->has_latest) s->superseded.fetch_add(1);
    s->latest.bytes.assign(data, data + size);
    s->latest.recv_utime = recv_utime;
    s->has_latest = true;
    return;
  }
  if (s->fifo.size() >= s->max_pending) {
    s->spare.push_back(std::move(s->fifo.front()));
    s->fifo.pop_front();
    s->dropped.fetch_add(1);
  }
  Pending p;
  if (!s->spare.empty()) {
    p = std::move(s->spare.back());
    s->spare.pop_back();
  }
  p.bytes.assign(data, data + size);
  p.recv_utime = recv_utime;
  s->fifo.push_back(std::move(p));
}

Status LcmBus::Subscribe(const std::string& channel, Delivery delivery, int max_pending, Handler handler) {
  if (lcm_ == nullptr) return FailedPrecondition("LCM not open");
  if (running_) return FailedPrecondition("subscribe before Start()");
  if (max_pending < 1) return InvalidArgument("max_pending of " + channel + " must be >= 1");
  auto s = std::make_unique<Sub>();
  s->channel = channel;
  s->delivery = delivery;
  s->max_pending = static_cast<size_t>(max_pending);
  s->handler = std::move(handler);
  s->bus = this;
  // Channel strings are regular expressions to LCM: anchor the exact name.
  s->sub = lcm_subscribe(lcm_, ("^" + channel + "$").c_str(), &OnLcmMessage, s.get());
  if (s->sub == nullptr) return Internal("lcm_subscribe failed for " + channel);
  // 0 = unlimited: LCM never discards a new message for this subscription (see the header).
  lcm_subscription_set_queue_capacity(s->sub, 0);
  subs_.push_back(std::move(s));
  return Status::Ok();
}

Status LcmBus::Publish(const std::string& channel, const std::vector<uint8_t>& bytes) {
  if (lcm_ == nullptr) return FailedPrecondition("LCM not open");
  if (bytes.empty()) return InvalidArgument("refusing to publish an empty message on " + channel);
  std::lock_guard<std::mutex> lock(publish_mutex_);
  if (lcm_publish(lcm_, channel.c_str(), bytes.data(), static_cast<unsigned>(bytes.size())) != 0) {
    return Internal("lcm_publish failed on " + channel);
  }
  return Status::Ok();
}

int LcmBus::Dispatch() {
  int calls = 0;
  for (auto& s : subs_) {
    if (s->delivery == Delivery::kLatest) {
      if (!s->has_latest) continue;
      s->has_latest = false;
      s->handled.fetch_add(1);
      s->handler(s->latest.bytes.data(), s->latest.bytes.size(), s->latest.recv_utime);
      ++calls;
      continue;
    }
    while (!s->fifo.empty()) {
      Pending p = std::move(s->fifo.front());
      s->fifo.pop_front();
      s->handled.fetch_add(1);
      s->handler(p.bytes.data(), p.bytes.size(), p.recv_utime);
      s->spare.push_back(std::move(p));
      ++calls;
    }
    if (s->spare.size() > s->max_pending) s->spare.resize(s->max_pending);
  }
  return calls;
}

int LcmBus::HandleOnce(int timeout_ms) {
  if (lcm_ == nullptr) return -1;
  const int r = lcm_handle_timeout(lcm_, timeout_ms);
  if (r < 0) return r;
  if (r > 0) {
    // Drain what is pending (LCM dispatches one message per call) before acting on any of it.
    for (int n = 1; n < kMaxPerDrain && lcm_handle_timeout(lcm_, 0) > 0; ++n) {
    }
  }
  return Dispatch();
}

void LcmBus::Start() {
  if (running_ || lcm_ == nullptr) return;
  running_ = true;
  thread_ = std::thread([this] {
    while (running_) HandleOnce(50);
  });
}

void LcmBus::Stop() {
  if (!running_) return;
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

std::vector<LcmBus::ChannelStats> LcmBus::Stats() const {
  std::vector<ChannelStats> out;
  for (const auto& s : subs_) {
    ChannelStats c;
    c.channel = s->channel;
    c.received = s->received.load();
    c.handled = s->handled.load();
    c.superseded = s->superseded.load();
    c.dropped = s->dropped.load();
    out.push_back(c);
  }
  return out;
}

}  // namespace pathformer::rt
