// The daemon's only contact with LCM: raw byte subscriptions and publishing. Decoding is the
// caller's (wire.h), so everything the bus delivers is untrusted bytes.
//
// Fresh data by construction: LCM's udpm provider discards the NEW message when a subscription's
// LCM queue is full, so a short LCM queue loses the end of a burst (the last set-point after a
// pause). Every subscription here therefore has an unlimited LCM queue whose C callback only
// copies the bytes into the subscription's own slot, and the receive thread drains everything
// pending before it calls any handler:
//   kLatest  one slot: a newer message replaces an unhandled older one (counted as superseded);
//            the handler sees the newest message of each drain. For streams (joint states,
//            depth frames, detections, commands).
//   kEvery   a FIFO of at most max_pending messages; beyond it the OLDEST is dropped (counted).
//            The handler sees each in arrival order. For task requests and e-stops.
// Memory is bounded by the slots plus what arrives during one drain (at most kMaxPerDrain
// messages are taken off LCM before the handlers run).
//
// Threads: Start() runs the receive thread that drains and calls the handlers; Publish may be
// called from any thread (serialised here). Subscribe before Start().
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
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
  enum class Delivery { kLatest, kEvery };
  static constexpr int kMaxPerDrain = 4096;

  struct ChannelStats {
    std::string channel;
    uint64_t received = 0;    // taken off LCM
    uint64_t handled = 0;     // given to the handler
    uint64_t superseded = 0;  // kLatest: replaced by a newer one before it was handled
    uint64_t dropped = 0;     // kEvery: oldest pushed out of a full FIFO
  };

  LcmBus() = default;
  ~LcmBus();
  LcmBus(const LcmBus&) = delete;
  LcmBus& operator=(const LcmBus&) = delete;

  Status Open(const std::string& url);
  Status Subscribe(const std::string& channel, Delivery delivery, int max_pending, Handler handler);
  // kEvery with max_pending = queue_capacity (the older spelling).
  Status Subscribe(const std::string& channel, int queue_capacity, Handler handler) {
    return Subscribe(channel, Delivery::kEvery, queue_capacity, std::move(handler));
  }
  Status Publish(const std::string& channel, const std::vector<uint8_t>& bytes);
  void Start();  // receive thread
  void Stop();   // joins it; handlers are not called afterwards
  // Receive-thread work without a thread (tests, single-threaded tools): waits up to timeout_ms
  // for a message, drains, calls the handlers. Returns the number of handler calls, < 0 on error.
  int HandleOnce(int timeout_ms);

  uint64_t received() const { return received_.load(); }
  // Snapshot of the per-channel counters (any thread).
  std::vector<ChannelStats> Stats() const;

  // Called by the C callback with a subscription's user pointer.
  static void Deliver(void* user, const uint8_t* data, size_t size, int64_t recv_utime);

 private:
  struct Pending {
    std::vector<uint8_t> bytes;
    int64_t recv_utime = 0;
  };
  struct Sub {
    std::string channel;
    Delivery delivery = Delivery::kEvery;
    size_t max_pending = 1;
    Handler handler;
    LcmBus* bus = nullptr;
    lcm_subscription_t* sub = nullptr;
    // receive thread only
    Pending latest;
    bool has_latest = false;
    std::deque<Pending> fifo;
    std::vector<Pending> spare;  // recycled buffers of the FIFO
    // any thread (Stats)
    std::atomic<uint64_t> received{0}, handled{0}, superseded{0}, dropped{0};
  };
  int Dispatch();

  lcm_t* lcm_ = nullptr;
  std::vector<std::unique_ptr<Sub>> subs_;
  std::mutex publish_mutex_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::atomic<uint64_t> received_{0};
};

}  // namespace pathformer::rt
