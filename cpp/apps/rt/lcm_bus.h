// The daemon's only contact with LCM: raw byte subscriptions and publishing. Decoding is the
// caller's (wire.h), so everything the bus delivers is untrusted bytes.
//
// Threads: Start() runs lcm_handle_timeout in a receive thread that calls the handlers; Publish
// may be called from any thread (serialised here). Subscribe before Start().
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "pathformer/common/status.h"

typedef struct _lcm_t lcm_t;
typedef struct _lcm_subscription_t lcm_subscription_t;

namespace pathformer::rt {

class LcmBus {
 public:
  using Handler = std::function<void(const uint8_t* data, size_t size, int64_t recv_utime)>;

  LcmBus() = default;
  ~LcmBus();
  LcmBus(const LcmBus&) = delete;
  LcmBus& operator=(const LcmBus&) = delete;

  Status Open(const std::string& url);
  // queue_capacity: messages LCM keeps per subscription before dropping the oldest.
  Status Subscribe(const std::string& channel, int queue_capacity, Handler handler);
  Status Publish(const std::string& channel, const std::vector<uint8_t>& bytes);
  void Start();  // receive thread
  void Stop();   // joins it; handlers are not called afterwards

  uint64_t received() const { return received_.load(); }

  // Called by the C callback with a subscription's user pointer.
  static void Deliver(void* user, const uint8_t* data, size_t size, int64_t recv_utime);

 private:
  struct Sub {
    std::string channel;
    Handler handler;
    LcmBus* bus = nullptr;
    lcm_subscription_t* sub = nullptr;
  };

  lcm_t* lcm_ = nullptr;
  std::vector<std::unique_ptr<Sub>> subs_;
  std::mutex publish_mutex_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::atomic<uint64_t> received_{0};
};

}  // namespace pathformer::rt
