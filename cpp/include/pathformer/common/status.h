// Errors as values: every fallible call of the core returns a Status (or fills an out-parameter
// and returns a Status). No exceptions cross the library boundary and none are thrown in hot loops.
#pragma once

#include <string>
#include <utility>

namespace pathformer {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,   // malformed input from outside (message, file, flag)
  kNotFound,          // missing file / key
  kOutOfRange,        // outside the lattice, Omega or joint limits
  kFailedPrecondition,// e.g. a model from another lattice, an empty map
  kNoSolution,        // IK failure, unreachable goal, dead end
  kCollision,         // a plan that would collide
  kInternal,
};

const char* StatusCodeName(StatusCode code);

class Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status Ok() { return Status(); }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "<code name>: <message>", or "ok".
  std::string ToString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidArgument(std::string m) { return Status(StatusCode::kInvalidArgument, std::move(m)); }
inline Status NotFound(std::string m) { return Status(StatusCode::kNotFound, std::move(m)); }
inline Status OutOfRange(std::string m) { return Status(StatusCode::kOutOfRange, std::move(m)); }
inline Status FailedPrecondition(std::string m) { return Status(StatusCode::kFailedPrecondition, std::move(m)); }
inline Status NoSolution(std::string m) { return Status(StatusCode::kNoSolution, std::move(m)); }
inline Status CollisionError(std::string m) { return Status(StatusCode::kCollision, std::move(m)); }
inline Status Internal(std::string m) { return Status(StatusCode::kInternal, std::move(m)); }

}  // namespace pathformer
