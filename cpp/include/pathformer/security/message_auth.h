// Authentication of command messages: HMAC-SHA256 tags, signing state and verification state.
//
// The tag of a message on channel C is HMAC-SHA256(secret, "pathformer-auth-v1" 0x00 C 0x00 E),
// where E is the message's wire encoding with its 32 tag bytes zeroed (proto_lcm/auth_t.lcm;
// python_train/pathformer/auth.py computes the same bytes). This unit knows nothing about LCM:
// the caller encodes, hands the bytes over, and writes the tag back.
//
// Invariants of AuthVerifier (the replay state, separate from any transport):
//   - a message is accepted only if its key id is trusted, its tag matches (constant-time
//     comparison), |utime - now| <= window and counter > the last counter accepted for that key;
//   - the last accepted counter advances only on acceptance, so a forged or stale message can
//     never block the real sender;
//   - every outcome is counted (accepted or one AuthReason).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "pathformer/common/status.h"

namespace pathformer {

constexpr size_t kAuthTagBytes = 32;
constexpr size_t kAuthSecretBytes = 32;
using AuthTag = std::array<uint8_t, kAuthTagBytes>;

struct AuthKey {
  std::string key_id;                                // [A-Za-z0-9_.-]{1,64}
  std::array<uint8_t, kAuthSecretBytes> secret{};
};

// The auth_t fields of one message, as received.
struct AuthFields {
  std::string key_id;
  int64_t counter = 0;
  int64_t utime = 0;
  AuthTag tag{};
};

enum class AuthReason : int { kAccepted = 0, kUnauthenticated, kUnknownKey, kBadTag, kStale, kReplayed, kCount };
const char* AuthReasonName(AuthReason r);  // "accepted", "unauthenticated", "unknown_key", ...

// True when key_id matches [A-Za-z0-9_.-]{1,64}.
bool ValidKeyId(const std::string& key_id);

// HMAC-SHA256 over the domain prefix, the channel and the encoding (tag bytes zeroed). Errors
// only if the crypto library fails.
Status ComputeAuthTag(const AuthKey& key, const std::string& channel, const uint8_t* encoding, size_t size,
                      AuthTag* tag);

// Equality in time independent of where the tags differ.
bool TagsEqual(const AuthTag& a, const AuthTag& b);

class AuthSigner {
 public:
  explicit AuthSigner(AuthKey key) : key_(std::move(key)) {}
  // Fields for the next message: counter = max(previous + 1, now_utime), so the counter also grows
  // across restarts of the sender and across short-lived processes sharing a key.
  AuthFields Next(int64_t now_utime);
  // The tag for an encoding made with `fields` and a zero tag.
  Status Tag(const std::string& channel, const uint8_t* encoding, size_t size, AuthTag* tag) const {
    return ComputeAuthTag(key_, channel, encoding, size, tag);
  }
  const std::string& key_id() const { return key_.key_id; }

 private:
  AuthKey key_;
  int64_t counter_ = 0;
};

class AuthVerifier {
 public:
  struct Config {
    int64_t window_us = 2000000;  // |utime - now| beyond this -> stale
  };
  AuthVerifier(std::vector<AuthKey> trusted, Config config);

  // Verdict on one message: `fields` as received, `encoding` the message re-encoded with a zero
  // tag. Counts the outcome; on kAccepted advances the key's counter.
  AuthReason Check(const AuthFields& fields, const std::string& channel, const uint8_t* encoding, size_t size,
                   int64_t now_utime);

  uint64_t count(AuthReason r) const { return counts_[static_cast<int>(r)]; }
  uint64_t rejected_total() const;
  // "accepted=N unauthenticated=N unknown_key=N bad_tag=N stale=N replayed=N".
  std::string Summary() const;
  bool Trusts(const std::string& key_id) const { return keys_.count(key_id) != 0; }

 private:
  struct KeyState {
    AuthKey key;
    int64_t last_counter = -1;
  };
  std::map<std::string, KeyState> keys_;
  Config cfg_;
  uint64_t counts_[static_cast<int>(AuthReason::kCount)] = {};
};

}  // namespace pathformer
