// pathformer_bench's "auth" section: the cost of authenticated commands on the command path
// (HMAC-SHA256 sign and verify of a joint_command_t, proto_lcm/auth_t.lcm) in microseconds per
// message, measured on the real encoder / decoder (pathformer_lcm_io) and OpenSSL.
#pragma once

#include "bench_stats.h"

namespace pathformer::bench {

// `messages` per timed batch, `batches` batches; per-message figures are batch means.
Json AuthBenchJson(int messages, int batches);

}  // namespace pathformer::bench
