// Signing and verifying the generated LCM messages that carry `auth` (proto_lcm/auth_t.lcm):
// the glue between pathformer/security/message_auth.h (bytes in, tag out) and the generated types.
//
// Layout invariant used by the verifier: `auth` is the last field of task_request_t,
// joint_command_t and estop_t, and `tag` the last field of auth_t, so the tag occupies the last 32
// bytes of the encoding. The signed bytes are therefore the received bytes with those zeroed: no
// re-encoding on the receive path (tests/lcm_io/lcm_auth_test.cc checks it against a re-encoding).
#pragma once

#include <cstring>
#include <string>
#include <vector>

#include "pathformer/io/lcm_codecs.h"
#include "pathformer/security/message_auth.h"
#include "pathformer_lcm/auth_t.hpp"

namespace pathformer {

AuthFields AuthFieldsOf(const pathformer_lcm::auth_t& a);

// Fills m->auth (signed by `signer` at now_utime, or unsigned when signer is null: key_id "", zero
// counter, utime and tag) and encodes m into *bytes.
template <typename Msg>
Status SignLcm(Msg* m, AuthSigner* signer, const std::string& channel, int64_t now_utime,
               std::vector<uint8_t>* bytes) {
  std::memset(m->auth.tag, 0, kAuthTagBytes);
  AuthFields f;
  if (signer != nullptr) f = signer->Next(now_utime);
  m->auth.key_id = f.key_id;
  m->auth.counter = f.counter;
  m->auth.utime = f.utime;
  *bytes = SerializeLcm(*m);
  if (bytes->size() < kAuthTagBytes) return Internal("encoding failed");
  if (signer == nullptr) return Status::Ok();
  AuthTag tag{};
  Status s = signer->Tag(channel, bytes->data(), bytes->size(), &tag);
  if (!s.ok()) return s;
  std::memcpy(m->auth.tag, tag.data(), kAuthTagBytes);
  std::memcpy(bytes->data() + bytes->size() - kAuthTagBytes, tag.data(), kAuthTagBytes);
  return Status::Ok();
}

// Verdict on a received message whose auth fields a decoder extracted; data/size are the bytes as
// received. *scratch is reused between calls (no allocation once warm).
AuthReason VerifyLcmAuth(const AuthFields& auth, const uint8_t* data, size_t size, const std::string& channel,
                         AuthVerifier* verifier, int64_t now_utime, std::vector<uint8_t>* scratch);

}  // namespace pathformer
