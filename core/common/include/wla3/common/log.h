// Logging to stderr: "2026-12-12T00:40:01.123Z I coordinator] message".
// Thread-safe; one line per statement. The level is process-wide (--log-level).
//
//   WLA3_LOG(kInfo, "coordinator") << "job " << id << " submitted";
#pragma once

#include <sstream>
#include <string>
#include <string_view>

#include "wla3/common/status.h"

namespace wla3 {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3, kOff = 4 };

void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();
// Accepts debug, info, warning (or warn), error, off.
Expected<LogLevel> ParseLogLevel(std::string_view name);

namespace internal {
class LogLine {
 public:
  LogLine(LogLevel level, std::string_view component) : level_(level), component_(component) {}
  ~LogLine();
  std::ostringstream& stream() { return out_; }

 private:
  LogLevel level_;
  std::string_view component_;
  std::ostringstream out_;
};
}  // namespace internal

}  // namespace wla3

namespace wla3::internal {
// Gives both arms of WLA3_LOG's conditional the type void (after glog's LogMessageVoidify).
struct LogVoidify {
  void operator&(std::ostream&) {}
};
}  // namespace wla3::internal

// An expression rather than an if-statement, so that `if (x) WLA3_LOG(...) << y; else`
// binds as written. Nothing after << is evaluated below the level.
#define WLA3_LOG(level, component)                        \
  (::wla3::LogLevel::level < ::wla3::GetLogLevel())       \
      ? (void)0                                           \
      : ::wla3::internal::LogVoidify() &                  \
            ::wla3::internal::LogLine(::wla3::LogLevel::level, component).stream()
