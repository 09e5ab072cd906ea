// Clocks and bounded waits. Every wait in wla3 has a Deadline.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace wla3 {

using SteadyClock = std::chrono::steady_clock;

// Nanoseconds on the monotonic clock (for durations, never for timestamps).
inline int64_t MonotonicNanos() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(SteadyClock::now().time_since_epoch())
      .count();
}
inline int64_t MonotonicMillis() { return MonotonicNanos() / 1000000; }
// Milliseconds since the Unix epoch (for timestamps stored or sent to peers).
int64_t WallMillis();
// "2026-12-12T00:40:01.123Z" for a WallMillis value.
std::string FormatUtc(int64_t wall_millis);

// A point in time after which a wait gives up.
class Deadline {
 public:
  static Deadline In(std::chrono::nanoseconds d) { return Deadline(SteadyClock::now() + d); }
  static Deadline InMillis(int64_t ms) { return In(std::chrono::milliseconds(ms)); }
  bool Expired() const { return SteadyClock::now() >= at_; }
  std::chrono::nanoseconds Remaining() const {
    auto r = at_ - SteadyClock::now();
    return r.count() > 0 ? std::chrono::duration_cast<std::chrono::nanoseconds>(r)
                         : std::chrono::nanoseconds(0);
  }
  SteadyClock::time_point at() const { return at_; }

 private:
  explicit Deadline(SteadyClock::time_point at) : at_(at) {}
  SteadyClock::time_point at_;
};

}  // namespace wla3
