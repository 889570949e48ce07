#include "pathformer/io/lcm_auth.h"

#include <gtest/gtest.h>

#include "pathformer_lcm/estop_t.hpp"
#include "pathformer_lcm/joint_command_t.hpp"
#include "pathformer_lcm/task_request_t.hpp"

namespace pathformer {
namespace {

AuthKey Key(const std::string& id) {
  AuthKey k;
  k.key_id = id;
  for (size_t i = 0; i < k.secret.size(); ++i) k.secret[i] = static_cast<uint8_t>(3 * i + 1);
  return k;
}

template <typename Msg>
void ExpectTagAtTheEndAndVerifiable(Msg m) {
  AuthSigner signer(Key("daemon"));
  AuthVerifier verifier({Key("daemon")}, AuthVerifier::Config{});
  const int64_t now = 1'800'000'000'000'000;
  std::vector<uint8_t> bytes, scratch;
  ASSERT_TRUE(SignLcm(&m, &signer, "CH", now, &bytes).ok());
  // The tag is the encoding's last 32 bytes ...
  ASSERT_GE(bytes.size(), kAuthTagBytes);
  EXPECT_EQ(0, std::memcmp(bytes.data() + bytes.size() - kAuthTagBytes, m.auth.tag, kAuthTagBytes));
  // ... so zeroing them gives exactly the encoding with a zero tag (what the signer hashed).
  Msg decoded;
  ASSERT_TRUE(ParseLcm(bytes.data(), bytes.size(), &decoded).ok());
  Msg zero = decoded;
  std::memset(zero.auth.tag, 0, kAuthTagBytes);
  std::vector<uint8_t> reencoded = SerializeLcm(zero), received_zeroed = bytes;
  std::memset(received_zeroed.data() + received_zeroed.size() - kAuthTagBytes, 0, kAuthTagBytes);
  EXPECT_EQ(reencoded, received_zeroed);
  const AuthFields f = AuthFieldsOf(decoded.auth);
  EXPECT_EQ(f.key_id, "daemon");
  EXPECT_EQ(VerifyLcmAuth(f, bytes.data(), bytes.size(), "CH", &verifier, now + 5, &scratch), AuthReason::kAccepted);
  EXPECT_EQ(VerifyLcmAuth(f, bytes.data(), bytes.size(), "CH", &verifier, now + 6, &scratch), AuthReason::kReplayed);
  // Unsigned: decodes, rejected as unauthenticated.
  ASSERT_TRUE(SignLcm(&m, nullptr, "CH", now, &bytes).ok());
  ASSERT_TRUE(ParseLcm(bytes.data(), bytes.size(), &decoded).ok());
  EXPECT_EQ(VerifyLcmAuth(AuthFieldsOf(decoded.auth), bytes.data(), bytes.size(), "CH", &verifier, now, &scratch),
            AuthReason::kUnauthenticated);
  EXPECT_EQ(VerifyLcmAuth(AuthFields{}, bytes.data(), 3, "CH", &verifier, now, &scratch), AuthReason::kUnauthenticated);
}

TEST(LcmAuth, JointCommandTaskRequestAndEStop) {
  pathformer_lcm::joint_command_t c{};
  c.utime = 1;
  c.seq = 2;
  c.gripper = 0;
  ExpectTagAtTheEndAndVerifiable(c);
  pathformer_lcm::task_request_t t{};
  t.request_id = 5;
  t.instruction = "reach 200 -230 5";
  t.decoder = "greedy";
  t.beam_width = 1;
  ExpectTagAtTheEndAndVerifiable(t);
  pathformer_lcm::estop_t e{};
  e.engage = 0;
  e.source = "test";
  ExpectTagAtTheEndAndVerifiable(e);
}

}  // namespace
}  // namespace pathformer
