#include "pathformer/security/message_auth.h"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>

#include <algorithm>
#include <cstdlib>
#include <memory>

namespace pathformer {
namespace {

constexpr char kDomain[] = "pathformer-auth-v1";

}  // namespace

const char* AuthReasonName(AuthReason r) {
  switch (r) {
    case AuthReason::kAccepted: return "accepted";
    case AuthReason::kUnauthenticated: return "unauthenticated";
    case AuthReason::kUnknownKey: return "unknown_key";
    case AuthReason::kBadTag: return "bad_tag";
    case AuthReason::kStale: return "stale";
    case AuthReason::kReplayed: return "replayed";
    case AuthReason::kCount: break;
  }
  return "unknown";
}

bool ValidKeyId(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '.' ||
           c == '-';
  });
}

Status ComputeAuthTag(const AuthKey& key, const std::string& channel, const uint8_t* encoding, size_t size,
                      AuthTag* tag) {
  // OpenSSL 3's EVP_MAC (HMAC_CTX is deprecated there), fed piecewise so that nothing is copied.
  // The algorithm is fetched once per process (thread-safe static initialisation, never freed).
  static EVP_MAC* const mac = EVP_MAC_fetch(nullptr, "HMAC", nullptr);
  if (mac == nullptr) return Internal("OpenSSL: no HMAC");
  EVP_MAC_CTX* ctx = EVP_MAC_CTX_new(mac);
  if (ctx == nullptr) return Internal("OpenSSL: EVP_MAC_CTX_new failed");
  std::unique_ptr<EVP_MAC_CTX, decltype(&EVP_MAC_CTX_free)> ctx_guard(ctx, &EVP_MAC_CTX_free);
  char digest[] = "SHA256";
  const OSSL_PARAM params[] = {OSSL_PARAM_construct_utf8_string("digest", digest, 0), OSSL_PARAM_construct_end()};
  const uint8_t zero = 0;
  size_t out_len = 0;
  if (EVP_MAC_init(ctx, key.secret.data(), key.secret.size(), params) != 1 ||
      EVP_MAC_update(ctx, reinterpret_cast<const uint8_t*>(kDomain), sizeof(kDomain) - 1) != 1 ||
      EVP_MAC_update(ctx, &zero, 1) != 1 ||
      EVP_MAC_update(ctx, reinterpret_cast<const uint8_t*>(channel.data()), channel.size()) != 1 ||
      EVP_MAC_update(ctx, &zero, 1) != 1 || (size > 0 && EVP_MAC_update(ctx, encoding, size) != 1) ||
      EVP_MAC_final(ctx, tag->data(), &out_len, tag->size()) != 1 || out_len != kAuthTagBytes) {
    return Internal("OpenSSL: HMAC-SHA256 failed");
  }
  return Status::Ok();
}

bool TagsEqual(const AuthTag& a, const AuthTag& b) { return CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0; }

AuthFields AuthSigner::Next(int64_t now_utime) {
  counter_ = std::max(counter_ + 1, now_utime);
  AuthFields f;
  f.key_id = key_.key_id;
  f.counter = counter_;
  f.utime = now_utime;
  return f;
}

AuthVerifier::AuthVerifier(std::vector<AuthKey> trusted, Config config) : cfg_(config) {
  for (AuthKey& k : trusted) {
    const std::string id = k.key_id;
    keys_[id].key = std::move(k);
  }
}

AuthReason AuthVerifier::Check(const AuthFields& f, const std::string& channel, const uint8_t* encoding, size_t size,
                               int64_t now_utime) {
  AuthReason r = AuthReason::kAccepted;
  auto it = keys_.find(f.key_id);
  AuthTag expected{};
  if (f.key_id.empty()) {
    r = AuthReason::kUnauthenticated;
  } else if (it == keys_.end()) {
    r = AuthReason::kUnknownKey;
  } else if (!ComputeAuthTag(it->second.key, channel, encoding, size, &expected).ok() || !TagsEqual(expected, f.tag)) {
    r = AuthReason::kBadTag;
  } else if (std::llabs(f.utime - now_utime) > cfg_.window_us) {
    r = AuthReason::kStale;
  } else if (f.counter <= it->second.last_counter) {
    r = AuthReason::kReplayed;
  } else {
    it->second.last_counter = f.counter;
  }
  ++counts_[static_cast<int>(r)];
  return r;
}

uint64_t AuthVerifier::rejected_total() const {
  uint64_t n = 0;
  for (int i = 1; i < static_cast<int>(AuthReason::kCount); ++i) n += counts_[i];
  return n;
}

std::string AuthVerifier::Summary() const {
  std::string s;
  for (int i = 0; i < static_cast<int>(AuthReason::kCount); ++i) {
    if (i > 0) s += ' ';
    s += AuthReasonName(static_cast<AuthReason>(i));
    s += '=';
    s += std::to_string(counts_[i]);
  }
  return s;
}

}  // namespace pathformer
