#include "wla3/stages/step_trace.h"

#include <algorithm>
#include <cstdio>
#include <fstream>

namespace wla3::stages {

StepTrace::StepTrace(int64_t first_step, int64_t steps)
    : first_(first_step), end_(first_step + std::max<int64_t>(steps, 0)) {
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
    int64_t origin = 0;
    if (!spans_.empty()) {
      origin = spans_.front().begin_ns;
      for (const Span& s : spans_) origin = std::min(origin, s.begin_ns);
    }
    out << "{\"displayTimeUnit\": \"ms\", \"traceEvents\": [\n";
    out << "{\"name\": \"process_name\", \"ph\": \"M\", \"pid\": " << rank
        << ", \"args\": {\"name\": \"rank " << rank << "\"}},\n";
    out << "{\"name\": \"thread_name\", \"ph\": \"M\", \"pid\": " << rank
        << ", \"tid\": 0, \"args\": {\"name\": \"training loop\"}},\n";
    out << "{\"name\": \"thread_name\", \"ph\": \"M\", \"pid\": " << rank
        << ", \"tid\": 1, \"args\": {\"name\": \"gradient exchange\"}}";
    char buf[256];
    for (const Span& s : spans_) {
      const double ts = (s.begin_ns - origin) / 1e3, dur = (s.end_ns - s.begin_ns) / 1e3;
      if (s.index >= 0) {
        std::snprintf(buf, sizeof buf,
                      ",\n{\"name\": \"%s %d\", \"cat\": \"exchange\", \"ph\": \"X\", \"pid\": %d, "
                      "\"tid\": %d, \"ts\": %.3f, \"dur\": %.3f, \"args\": {\"step\": %lld}}",
                      s.name, s.index, rank, s.track, ts, dur, static_cast<long long>(s.step));
      } else {
        std::snprintf(buf, sizeof buf,
                      ",\n{\"name\": \"%s\", \"cat\": \"step\", \"ph\": \"X\", \"pid\": %d, "
                      "\"tid\": %d, \"ts\": %.3f, \"dur\": %.3f, \"args\": {\"step\": %lld}}",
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
