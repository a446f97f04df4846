// Status: the result of an operation that can fail on bad input (a file, a message, a config).
//
// Library code returns a Status (or a Result<T>) instead of throwing across its boundary; the
// message names what was wrong and where, e.g.
//   "01_01.c3d: parameter section at block 2: POINT:LABELS runs past the section (offset 9120)".
//
//   Result<C3dFile> file = ReadC3d(path);
//   if (!file.ok()) { std::cerr << file.status().message() << "\n"; return 1; }
//   Use(file.value());
#pragma once

#include <optional>
#include <string>
#include <utility>

namespace mocap {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,   // the caller's input is malformed (bad flag, bad config value, NaN)
  kNotFound,          // a file, topic, bone or marker that was named does not exist
  kDataLoss,          // a file or message is truncated or corrupt
  kUnavailable,       // an endpoint or device cannot be reached
  kFailedPrecondition,  // the input is well formed but cannot be used (too few frames, no motion)
  kInternal,          // a bug: an invariant did not hold
};

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return {}; }
  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }

  // A copy whose message starts with `context: `, for adding the file name or position.
  Status WithContext(const std::string& context) const {
    if (ok()) return *this;
    return Status(code_, context + ": " + message_);
  }

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidArgument(std::string m) { return {StatusCode::kInvalidArgument, std::move(m)}; }
inline Status NotFound(std::string m) { return {StatusCode::kNotFound, std::move(m)}; }
inline Status DataLoss(std::string m) { return {StatusCode::kDataLoss, std::move(m)}; }
inline Status Unavailable(std::string m) { return {StatusCode::kUnavailable, std::move(m)}; }
inline Status FailedPrecondition(std::string m) {
  return {StatusCode::kFailedPrecondition, std::move(m)};
}
inline Status Internal(std::string m) { return {StatusCode::kInternal, std::move(m)}; }

// A value or the Status that explains why there is none.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}   // NOLINT: implicit by design
  Result(Status status) : status_(std::move(status)) {}  // NOLINT: implicit by design

  bool ok() const { return status_.ok() && value_.has_value(); }
  const Status& status() const { return status_; }
  const T& value() const& { return *value_; }
  T& value() & { return *value_; }
  T&& value() && { return std::move(*value_); }
  const T& operator*() const& { return *value_; }
  T& operator*() & { return *value_; }
  const T* operator->() const { return &*value_; }
  T* operator->() { return &*value_; }

 private:
  Status status_;
  std::optional<T> value_;
};

}  // namespace mocap
