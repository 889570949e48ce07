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
  Sub* s = static_cast<Sub*>(user);
  s->bus->received_.fetch_add(1);
  s->handler(data, size, recv_utime);
}

Status LcmBus::Subscribe(const std::string& channel, int queue_capacity, Handler handler) {
  if (lcm_ == nullptr) return FailedPrecondition("LCM not open");
  if (running_) return FailedPrecondition("subscribe before Start()");
  auto s = std::make_unique<Sub>();
  s->channel = channel;
  s->handler = std::move(handler);
  s->bus = this;
  // Channel strings are regular expressions to LCM: anchor the exact name.
  s->sub = lcm_subscribe(lcm_, ("^" + channel + "$").c_str(),
                         &OnLcmMessage, s.get());
  if (s->sub == nullptr) return Internal("lcm_subscribe failed for " + channel);
  if (queue_capacity > 0) lcm_subscription_set_queue_capacity(s->sub, queue_capacity);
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

void LcmBus::Start() {
  if (running_ || lcm_ == nullptr) return;
  running_ = true;
  thread_ = std::thread([this] {
    while (running_) lcm_handle_timeout(lcm_, 50);
  });
}

void LcmBus::Stop() {
  if (!running_) return;
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

}  // namespace pathformer::rt
