#include "wla3/common/log.h"

#include <atomic>
#include <cstdio>
#include <mutex>

#include "wla3/common/clock.h"

namespace wla3 {
namespace {
std::atomic<int> g_level{static_cast<int>(LogLevel::kInfo)};
std::mutex g_write_mu;
}  // namespace

void SetLogLevel(LogLevel level) { g_level.store(static_cast<int>(level)); }
LogLevel GetLogLevel() { return static_cast<LogLevel>(g_level.load(std::memory_order_relaxed)); }

Expected<LogLevel> ParseLogLevel(std::string_view name) {
  if (name == "debug") return LogLevel::kDebug;
  if (name == "info") return LogLevel::kInfo;
  if (name == "warning" || name == "warn") return LogLevel::kWarning;
  if (name == "error") return LogLevel::kError;
  if (name == "off") return LogLevel::kOff;
  return Status::InvalidArgument("unknown log level '" + std::string(name) +
                                 "' (valid: debug, info, warning, error, off)");
}

namespace internal {
LogLine::~LogLine() {
  static constexpr char kLetters[] = {'D', 'I', 'W', 'E', 'O'};
  std::string line = FormatUtc(WallMillis());
  line += ' ';
  line += kLetters[static_cast<int>(level_)];
  line += ' ';
  line += component_;
  line += "] ";
  line += out_.str();
  line += '\n';
  std::lock_guard<std::mutex> lock(g_write_mu);
  std::fwrite(line.data(), 1, line.size(), stderr);
}
}  // namespace internal

}  // namespace wla3
