// Status and Expected<T>: how wla3 reports failures a caller can act on.
//
// A Status is either OK or carries a Code and a message that names what failed, where,
// and (when known) what to do about it. Expected<T> holds a T or a non-OK Status.
// Broken invariants are not Statuses: they use WLA3_CHECK (check.h). See docs/errors.md.
//
//   Expected<JobSpec> spec = ParseJobSpec(text, "doctor.yaml");
//   if (!spec.ok()) return spec.status();
//   Use(*spec);
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace wla3 {

enum class Code {
  kOk = 0,
  kInvalidArgument,     // the caller's input is wrong (spec, flag, message field)
  kNotFound,            // a named thing (job, file, artifact) does not exist
  kAlreadyExists,       // a thing that must be unique exists already
  kFailedPrecondition,  // the system is not in a state that allows the request
  kOutOfRange,          // a value outside its documented range
  kCorruption,          // stored data failed a checksum or structural check
  kIoError,             // the OS refused a file or socket operation
  kUnavailable,         // a peer or service cannot be reached (try again later)
  kTimeout,             // a bounded wait ran out
  kCancelled,           // the operation was cancelled on request
  kInternal,            // a failure inside wla3 that is not the caller's fault
};

// The stable lower-case name of a code ("invalid_argument"), used in replies and JSON.
std::string_view CodeName(Code code);

class [[nodiscard]] Status {
 public:
  Status() = default;  // OK
  Status(Code code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return {}; }
  static Status InvalidArgument(std::string m) { return {Code::kInvalidArgument, std::move(m)}; }
  static Status NotFound(std::string m) { return {Code::kNotFound, std::move(m)}; }
  static Status AlreadyExists(std::string m) { return {Code::kAlreadyExists, std::move(m)}; }
  static Status FailedPrecondition(std::string m) {
    return {Code::kFailedPrecondition, std::move(m)};
  }
  static Status OutOfRange(std::string m) { return {Code::kOutOfRange, std::move(m)}; }
  static Status Corruption(std::string m) { return {Code::kCorruption, std::move(m)}; }
  static Status IoError(std::string m) { return {Code::kIoError, std::move(m)}; }
  static Status Unavailable(std::string m) { return {Code::kUnavailable, std::move(m)}; }
  static Status Timeout(std::string m) { return {Code::kTimeout, std::move(m)}; }
  static Status Cancelled(std::string m) { return {Code::kCancelled, std::move(m)}; }
  static Status Internal(std::string m) { return {Code::kInternal, std::move(m)}; }

  bool ok() const { return code_ == Code::kOk; }
  Code code() const { return code_; }
  const std::string& message() const { return message_; }
  // "invalid_argument: doctor.yaml:3:5: ..." or "ok".
  std::string ToString() const;

  // Returns a copy whose message is "context: message" (same code); OK stays OK.
  Status WithContext(std::string_view context) const;

 private:
  Code code_ = Code::kOk;
  std::string message_;
};

// Holds a value or an error. Accessing the value of an error is a broken invariant.
template <typename T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : v_(std::move(value)) {}         // NOLINT: implicit by design
  Expected(Status status) : v_(std::move(status)) {}  // NOLINT: implicit by design

  bool ok() const { return std::holds_alternative<T>(v_); }
  const Status& status() const {
    static const Status kOkStatus;
    return ok() ? kOkStatus : std::get<Status>(v_);
  }
  T& value() & { return std::get<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  std::variant<T, Status> v_;
};

}  // namespace wla3

// Returns early from a function returning Status or Expected<U> when `expr` fails.
#define WLA3_RETURN_IF_ERROR(expr)               \
  do {                                           \
    ::wla3::Status wla3_status_ = (expr);        \
    if (!wla3_status_.ok()) return wla3_status_; \
  } while (0)

#define WLA3_CONCAT_INNER_(a, b) a##b
#define WLA3_CONCAT_(a, b) WLA3_CONCAT_INNER_(a, b)
// WLA3_ASSIGN_OR_RETURN(auto x, MaybeX()); — binds the value or returns the error.
#define WLA3_ASSIGN_OR_RETURN(lhs, expr)                    \
  auto WLA3_CONCAT_(wla3_expected_, __LINE__) = (expr);     \
  if (!WLA3_CONCAT_(wla3_expected_, __LINE__).ok())         \
    return WLA3_CONCAT_(wla3_expected_, __LINE__).status(); \
  lhs = std::move(WLA3_CONCAT_(wla3_expected_, __LINE__)).value()
