// The daemon's wire codecs for task requests: the decoder names travel both ways ("greedy",
// "beam" with its width, "wide_beam"), anything else is refused with the reason.
#include "wire.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "pathformer/io/lcm_codecs.h"
#include "pathformer/security/message_auth.h"

namespace pathformer::rt {
namespace {

TaskMsg Reach() {
  TaskMsg t;
  t.request_id = 7;
  t.primitive = kPrimReach;
  t.target_mm = Eigen::Vector3d(200, -230, 5);
  return t;
}

Status RoundTrip(const TaskMsg& in, TaskMsg* out) {
  AuthKey key;
  key.key_id = "test";
  key.secret.fill(3);
  AuthSigner signer(key);
  std::vector<uint8_t> bytes;
  Status s = EncodeTask(in, &signer, "PATHFORMER_TASK", &bytes);
  if (!s.ok()) return s;
  return DecodeTask(bytes.data(), bytes.size(), out);
}

TEST(WireTask, DecoderNamesRoundTrip) {
  TaskMsg greedy = Reach(), beam = Reach(), wide = Reach(), out;
  ASSERT_TRUE(RoundTrip(greedy, &out).ok());
  EXPECT_FALSE(out.beam);
  EXPECT_FALSE(out.wide_beam);
  beam.beam = true;
  beam.beam_width = 6;
  ASSERT_TRUE(RoundTrip(beam, &out).ok());
  EXPECT_TRUE(out.beam);
  EXPECT_FALSE(out.wide_beam);
  EXPECT_EQ(out.beam_width, 6);
  wide.wide_beam = true;
  ASSERT_TRUE(RoundTrip(wide, &out).ok());
  EXPECT_FALSE(out.beam);
  EXPECT_TRUE(out.wide_beam);
}

TEST(WireTask, UnknownDecoderIsRefused) {
  pathformer_lcm::task_request_t m;
  m.utime = 1;
  m.request_id = 3;
  m.primitive = kPrimReach;
  m.target_mm[0] = 200;
  m.target_mm[1] = -230;
  m.target_mm[2] = 5;
  m.decoder = "sampling";
  m.beam_width = 1;
  m.preempt = false;
  std::vector<uint8_t> bytes(m.getEncodedSize());
  ASSERT_EQ(m.encode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()));
  TaskMsg out;
  const Status s = DecodeTask(bytes.data(), bytes.size(), &out);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("wide_beam"), std::string::npos) << s.ToString();
}

}  // namespace
}  // namespace pathformer::rt
