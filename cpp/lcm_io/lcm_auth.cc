#include "pathformer/io/lcm_auth.h"

namespace pathformer {

AuthFields AuthFieldsOf(const pathformer_lcm::auth_t& a) {
  AuthFields f;
  f.key_id = a.key_id;
  f.counter = a.counter;
  f.utime = a.utime;
  std::memcpy(f.tag.data(), a.tag, kAuthTagBytes);
  return f;
}

AuthReason VerifyLcmAuth(const AuthFields& auth, const uint8_t* data, size_t size, const std::string& channel,
                         AuthVerifier* verifier, int64_t now_utime, std::vector<uint8_t>* scratch) {
  if (data == nullptr || size < kAuthTagBytes) return verifier->Check(AuthFields{}, channel, nullptr, 0, now_utime);
  scratch->assign(data, data + size);
  std::memset(scratch->data() + size - kAuthTagBytes, 0, kAuthTagBytes);
  return verifier->Check(auth, channel, scratch->data(), scratch->size(), now_utime);
}

}  // namespace pathformer
