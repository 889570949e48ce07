#include "pathformer/security/message_auth.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

namespace pathformer {
namespace {

AuthKey Key(const std::string& id, uint8_t fill) {
  AuthKey k;
  k.key_id = id;
  for (size_t i = 0; i < k.secret.size(); ++i) k.secret[i] = static_cast<uint8_t>(fill + i);
  return k;
}

std::string Hex(const AuthTag& t) {
  std::string s;
  char b[3];
  for (uint8_t v : t) {
    std::snprintf(b, sizeof(b), "%02x", v);
    s += b;
  }
  return s;
}

TEST(MessageAuth, TagIsHmacSha256OverDomainChannelAndEncoding) {
  // Reference computed independently with Python's hmac module:
  //   hmac.new(bytes(range(32)), b"pathformer-auth-v1\0CH\0" + b"abc", hashlib.sha256).hexdigest()
  AuthTag tag{};
  const std::string enc = "abc";
  ASSERT_TRUE(ComputeAuthTag(Key("k", 0), "CH", reinterpret_cast<const uint8_t*>(enc.data()), enc.size(), &tag).ok());
  EXPECT_EQ(Hex(tag), "0e4dc4e4a972568e6e4290a71b1a64cb89cfad555bf7720eb1edcddca37ba5d5");
}

TEST(MessageAuth, ValidKeyIds) {
  EXPECT_TRUE(ValidKeyId("daemon"));
  EXPECT_TRUE(ValidKeyId("cmd-2.x_Y"));
  EXPECT_FALSE(ValidKeyId(""));
  EXPECT_FALSE(ValidKeyId("a b"));
  EXPECT_FALSE(ValidKeyId("../x"));
  EXPECT_FALSE(ValidKeyId(std::string(65, 'a')));
}

class VerifierTest : public ::testing::Test {
 protected:
  VerifierTest() : signer_(Key("cmd", 1)), verifier_({Key("cmd", 1), Key("test", 7)}, AuthVerifier::Config{1000000}) {}

  // A "message": its encoding is body bytes + the auth fields; the tag is not part of it (zeroed).
  AuthFields Sign(const std::vector<uint8_t>& body, const std::string& ch, int64_t now) {
    AuthFields f = signer_.Next(now);
    EXPECT_TRUE(signer_.Tag(ch, body.data(), body.size(), &f.tag).ok());
    return f;
  }
  AuthReason Check(const AuthFields& f, const std::vector<uint8_t>& body, const std::string& ch, int64_t now) {
    return verifier_.Check(f, ch, body.data(), body.size(), now);
  }

  AuthSigner signer_;
  AuthVerifier verifier_;
  const std::vector<uint8_t> body_{1, 2, 3, 4, 5, 6, 7, 8};
  const int64_t t0_ = 1'800'000'000'000'000;
};

TEST_F(VerifierTest, AcceptsAFreshSignedMessageOnce) {
  const AuthFields f = Sign(body_, "CH", t0_);
  EXPECT_EQ(Check(f, body_, "CH", t0_ + 10), AuthReason::kAccepted);
  EXPECT_EQ(Check(f, body_, "CH", t0_ + 20), AuthReason::kReplayed);
  const AuthFields g = Sign(body_, "CH", t0_ + 30);
  EXPECT_GT(g.counter, f.counter);
  EXPECT_EQ(Check(g, body_, "CH", t0_ + 40), AuthReason::kAccepted);
  EXPECT_EQ(verifier_.count(AuthReason::kAccepted), 2u);
  EXPECT_EQ(verifier_.count(AuthReason::kReplayed), 1u);
  EXPECT_EQ(verifier_.rejected_total(), 1u);
}

TEST_F(VerifierTest, CounterGrowsEvenWhenTheClockStandsStill) {
  const AuthFields a = signer_.Next(t0_), b = signer_.Next(t0_), c = signer_.Next(t0_ - 5);
  EXPECT_LT(a.counter, b.counter);
  EXPECT_LT(b.counter, c.counter);
}

TEST_F(VerifierTest, RejectsEveryBitFlipOfTagAndBody) {
  const AuthFields f = Sign(body_, "CH", t0_);
  for (size_t byte = 0; byte < kAuthTagBytes; ++byte) {
    AuthFields g = f;
    g.tag[byte] ^= static_cast<uint8_t>(1u << (byte % 8));
    EXPECT_EQ(Check(g, body_, "CH", t0_), AuthReason::kBadTag) << byte;
  }
  for (size_t bit = 0; bit < body_.size() * 8; ++bit) {
    std::vector<uint8_t> b = body_;
    b[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
    EXPECT_EQ(Check(f, b, "CH", t0_), AuthReason::kBadTag) << bit;
  }
  // The genuine message still passes after all those forgeries (they did not advance the counter).
  EXPECT_EQ(Check(f, body_, "CH", t0_), AuthReason::kAccepted);
}

TEST_F(VerifierTest, RejectsOtherChannelUnknownWrongKeyUnsignedAndStale) {
  const AuthFields f = Sign(body_, "CH", t0_);
  EXPECT_EQ(Check(f, body_, "OTHER", t0_), AuthReason::kBadTag);
  AuthFields unknown = f;
  unknown.key_id = "mallory";
  EXPECT_EQ(Check(unknown, body_, "CH", t0_), AuthReason::kUnknownKey);
  AuthFields wrong = f;
  wrong.key_id = "test";  // trusted id, but the tag was made with cmd's secret
  EXPECT_EQ(Check(wrong, body_, "CH", t0_), AuthReason::kBadTag);
  AuthFields none;
  EXPECT_EQ(Check(none, body_, "CH", t0_), AuthReason::kUnauthenticated);
  EXPECT_EQ(Check(f, body_, "CH", t0_ + 1'000'001), AuthReason::kStale);
  EXPECT_EQ(Check(f, body_, "CH", t0_ - 1'000'001), AuthReason::kStale);
  EXPECT_EQ(Check(f, body_, "CH", t0_ + 999'999), AuthReason::kAccepted);
  EXPECT_EQ(verifier_.Summary(), "accepted=1 unauthenticated=1 unknown_key=1 bad_tag=2 stale=2 replayed=0");
}

}  // namespace
}  // namespace pathformer
