#include "bench_auth.h"

#include <chrono>
#include <string>
#include <vector>

#include "pathformer/io/lcm_auth.h"
#include "pathformer_lcm/joint_command_t.hpp"

namespace pathformer::bench {
namespace {

double UsPerMessage(std::chrono::steady_clock::time_point t0, int n) {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / n;
}

}  // namespace

Json AuthBenchJson(int messages, int batches) {
  AuthKey key;
  key.key_id = "daemon";
  for (size_t i = 0; i < key.secret.size(); ++i) key.secret[i] = static_cast<uint8_t>(17 * i + 5);
  AuthSigner signer(key);
  AuthVerifier verifier({key}, AuthVerifier::Config{});
  const std::string channel = "PATHFORMER_JOINT_COMMAND";
  JointCommand c;
  c.utime = 1'800'000'000'000'000;
  for (int i = 0; i < 6; ++i) {
    c.position_rad[i] = 0.1 * i;
    c.velocity_rad_s[i] = 0.01 * i;
  }
  pathformer_lcm::joint_command_t m;
  ToLcm(c, &m);
  std::vector<uint8_t> bytes, scratch;
  std::vector<std::vector<uint8_t>> signed_msgs(static_cast<size_t>(messages));
  std::vector<double> encode_us, sign_us, verify_us, decode_us;
  int64_t now = c.utime;
  uint64_t rejected = 0;
  for (int b = 0; b < batches; ++b) {
    // Encoding alone (the unsigned cost), then encode + sign, then decode alone, then decode + verify.
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < messages; ++i) SignLcm(&m, nullptr, channel, now, &bytes);
    encode_us.push_back(UsPerMessage(t0, messages));
    t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < messages; ++i) {
      m.seq = static_cast<int64_t>(b) * messages + i;
      SignLcm(&m, &signer, channel, ++now, &signed_msgs[static_cast<size_t>(i)]);
    }
    sign_us.push_back(UsPerMessage(t0, messages));
    pathformer_lcm::joint_command_t d;
    JointCommand out;
    t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < messages; ++i) {
      const auto& s = signed_msgs[static_cast<size_t>(i)];
      DecodeMessage(s.data(), s.size(), &d, &out);
    }
    decode_us.push_back(UsPerMessage(t0, messages));
    t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < messages; ++i) {
      const auto& s = signed_msgs[static_cast<size_t>(i)];
      if (!DecodeMessage(s.data(), s.size(), &d, &out).ok() ||
          VerifyLcmAuth(AuthFieldsOf(d.auth), s.data(), s.size(), channel, &verifier, now, &scratch) !=
              AuthReason::kAccepted) {
        ++rejected;
      }
    }
    verify_us.push_back(UsPerMessage(t0, messages));
  }
  std::vector<double> sign_overhead, verify_overhead;
  for (size_t i = 0; i < sign_us.size(); ++i) {
    sign_overhead.push_back(sign_us[i] - encode_us[i]);
    verify_overhead.push_back(verify_us[i] - decode_us[i]);
  }
  return Json{{"message", "joint_command_t"},
              {"bytes", bytes.size()},
              {"algorithm", "HMAC-SHA256 (OpenSSL EVP_MAC)"},
              {"messages_per_batch", messages},
              {"batches", batches},
              {"encode_us", Summary(encode_us)},
              {"encode_sign_us", Summary(sign_us)},
              {"sign_overhead_us", Summary(sign_overhead)},
              {"decode_us", Summary(decode_us)},
              {"decode_verify_us", Summary(verify_us)},
              {"verify_overhead_us", Summary(verify_overhead)},
              {"verify_rejected", rejected},
              {"note", "per message, batch means; *_overhead = with auth minus without"}};
}

}  // namespace pathformer::bench
