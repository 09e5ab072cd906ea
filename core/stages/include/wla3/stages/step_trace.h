// A timeline of training steps in the Chrome trace-event format (trace.json), which
// Perfetto (ui.perfetto.dev) and chrome://tracing open: per rank, the loop's forward,
// loss synchronisation, backward, the wait for the gradient exchange and the optimiser
// on one track, and each gradient bucket's exchange on a second track, so that one sees
// how much of the exchange overlaps backward (Horovod Timeline's view). Training stages
// write one per rank with `trace: true` (rank-<r>/trace.json, the first trace_steps steps
// of the attempt).
//
//   StepTrace trace(/*first_step=*/0, /*steps=*/100);
//   options.trace = &trace;                       // TrainingLoopOptions
//   ... loop.Run(...) ...
//   WLA3_RETURN_IF_ERROR(trace.Write(dir + "/trace.json", rank));
//
// Bounds: spans of steps [first_step, first_step + steps) only, at most kMaxSpans in all;
// the storage is reserved up front, so recording allocates nothing per step.
// Thread-safety: Record from the loop's thread only (bucket spans are handed over by the
// loop after the exchange finished).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::stages {

// The two tracks of a rank's timeline.
enum class TraceTrack : int { kLoop = 0, kExchange = 1 };

class StepTrace {
 public:
  static constexpr size_t kMaxSpans = 1 << 20;
  StepTrace(int64_t first_step, int64_t steps);

  // Whether spans of `step` are kept.
  bool Wants(int64_t step) const { return step >= first_ && step < end_; }
  // A span [begin_ns, end_ns) of MonotonicNanos on `track`. `name` must be a string
  // literal (kept by pointer); `index` is shown after it when >= 0 ("bucket 3").
  void Record(const char* name, TraceTrack track, int64_t step, int64_t begin_ns, int64_t end_ns,
              int index = -1);
  size_t size() const { return spans_.size(); }

  // Writes the trace: {"traceEvents": [...], "displayTimeUnit": "ms"}, complete events
  // ("ph": "X"; ts in microseconds of wall-clock time, dur in microseconds) with pid
  // `rank` and one tid per track, named by metadata events; args carry the step. The
  // spans are measured on the monotonic clock and shifted by the wall clock's offset
  // when the trace was created, so the traces of several ranks line up (on other hosts,
  // as well as their clocks agree). Atomic (temp + rename).
  // Errors: IoError.
  Status Write(const std::string& path, int rank) const;

 private:
  struct Span {
    const char* name;
    int track;
    int index;
    int64_t step, begin_ns, end_ns;
  };
  int64_t first_, end_;
  int64_t wall_offset_ns_ = 0;  // wall clock minus monotonic clock at construction
  std::vector<Span> spans_;
};

}  // namespace wla3::stages
