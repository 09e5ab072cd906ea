#include "wla3/stages/step_trace.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>

#include "wla3/common/clock.h"

namespace wla3::stages {

StepTrace::StepTrace(int64_t first_step, int64_t steps)
    : first_(first_step), end_(first_step + std::max<int64_t>(steps, 0)) {
  wall_offset_ns_ = std::chrono::duration_cast<std::chrono::nanoseconds>(
                        std::chrono::system_clock::now().time_since_epoch())
                        .count() -
                    MonotonicNanos();
  // Forward, sync, backward, wait, optimiser and a few buckets per step.
  spans_.reserve(static_cast<size_t>(
      std::min<int64_t>(std::max<int64_t>(steps, 0) * 12, static_cast<int64_t>(kMaxSpans))));
}

void StepTrace::Record(const char* name, TraceTrack track, int64_t step, int64_t begin_ns,
                       int64_t end_ns, int index) {
  if (!Wants(step) || spans_.size() >= kMaxSpans) return;
  spans_.push_back({name, static_cast<int>(track), index, step, begin_ns, end_ns});
}

Status StepTrace::Write(const std::string& path, int rank) const {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return Status::IoError("trace: cannot write " + tmp);
    out << "{\"displayTimeUnit\": \"ms\", \"traceEvents\": [\n";
    out << "{\"name\": \"process_name\", \"ph\": \"M\", \"pid\": " << rank
        << ", \"args\": {\"name\": \"rank " << rank << "\"}},\n";
    out << "{\"name\": \"thread_name\", \"ph\": \"M\", \"pid\": " << rank
        << ", \"tid\": 0, \"args\": {\"name\": \"training loop\"}},\n";
    out << "{\"name\": \"thread_name\", \"ph\": \"M\", \"pid\": " << rank
        << ", \"tid\": 1, \"args\": {\"name\": \"gradient exchange\"}}";
    char buf[256];
    for (const Span& s : spans_) {
      // Microseconds of wall-clock time, written exactly (a double would round them).
      const int64_t wall_ns = s.begin_ns + wall_offset_ns_;
      char ts[40];
      std::snprintf(ts, sizeof ts, "%lld.%03lld", static_cast<long long>(wall_ns / 1000),
                    static_cast<long long>(wall_ns % 1000));
      const double dur = (s.end_ns - s.begin_ns) / 1e3;
      if (s.index >= 0) {
        std::snprintf(buf, sizeof buf,
                      ",\n{\"name\": \"%s %d\", \"cat\": \"exchange\", \"ph\": \"X\", \"pid\": %d, "
                      "\"tid\": %d, \"ts\": %s, \"dur\": %.3f, \"args\": {\"step\": %lld}}",
                      s.name, s.index, rank, s.track, ts, dur, static_cast<long long>(s.step));
      } else {
        std::snprintf(buf, sizeof buf,
                      ",\n{\"name\": \"%s\", \"cat\": \"step\", \"ph\": \"X\", \"pid\": %d, "
                      "\"tid\": %d, \"ts\": %s, \"dur\": %.3f, \"args\": {\"step\": %lld}}",
                      s.name, rank, s.track, ts, dur, static_cast<long long>(s.step));
      }
      out << buf;
    }
    out << "\n]}\n";
    out.close();
    if (!out) return Status::IoError("trace: writing " + tmp + " failed (disk full?)");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    return Status::IoError("trace: cannot rename " + tmp + " to " + path);
  return Status::Ok();
}

}  // namespace wla3::stages
