#include "lcm_bus.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace pathformer::rt {
namespace {

// LCM's in-process provider: real lcm_publish / lcm_handle, no network.
TEST(LcmBus, LatestKeepsTheNewestEveryKeepsOrderAndDropsTheOldest) {
  LcmBus bus;
  ASSERT_TRUE(bus.Open("memq://").ok());
  std::vector<std::string> latest, every;
  auto text = [](const uint8_t* d, size_t n) { return std::string(reinterpret_cast<const char*>(d), n); };
  ASSERT_TRUE(bus.Subscribe("STREAM", LcmBus::Delivery::kLatest, 1,
                            [&](const uint8_t* d, size_t n, int64_t) { latest.push_back(text(d, n)); }).ok());
  ASSERT_TRUE(bus.Subscribe("REQ", LcmBus::Delivery::kEvery, 3,
                            [&](const uint8_t* d, size_t n, int64_t) { every.push_back(text(d, n)); }).ok());
  EXPECT_FALSE(bus.Subscribe("BAD", LcmBus::Delivery::kEvery, 0, [](const uint8_t*, size_t, int64_t) {}).ok());
  // A burst far beyond LCM's default queue of 30: nothing is lost to LCM, the newest wins.
  for (int i = 0; i < 100; ++i) {
    const std::string s = "s" + std::to_string(i);
    ASSERT_TRUE(bus.Publish("STREAM", std::vector<uint8_t>(s.begin(), s.end())).ok());
  }
  for (int i = 0; i < 5; ++i) {
    const std::string s = "r" + std::to_string(i);
    ASSERT_TRUE(bus.Publish("REQ", std::vector<uint8_t>(s.begin(), s.end())).ok());
  }
  int calls = 0;
  for (int k = 0; k < 5 && calls < 4; ++k) calls += bus.HandleOnce(10);
  EXPECT_EQ(latest, (std::vector<std::string>{"s99"}));
  EXPECT_EQ(every, (std::vector<std::string>{"r2", "r3", "r4"}));
  const auto stats = bus.Stats();
  ASSERT_EQ(stats.size(), 2u);
  EXPECT_EQ(stats[0].received, 100u);
  EXPECT_EQ(stats[0].superseded, 99u);
  EXPECT_EQ(stats[0].handled, 1u);
  EXPECT_EQ(stats[1].received, 5u);
  EXPECT_EQ(stats[1].dropped, 2u);
  EXPECT_EQ(stats[1].handled, 3u);
  EXPECT_FALSE(bus.Publish("STREAM", {}).ok());
}

}  // namespace
}  // namespace pathformer::rt
