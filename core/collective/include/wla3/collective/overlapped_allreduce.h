// OverlappedAllreduce: the bucketed allreduce of one buffer, run on a thread of its own
// while the buffer is still being produced, so that sending the parts that are done
// overlaps with producing the rest (gradients during a backward pass).
//
//   OverlappedAllreduce exchange(&allreduce);          // same buckets as allreduce.Run
//   exchange.Start(grads, n, step);
//   ... exchange.MarkFinal(begin, end);               // as ranges become final
//   Status s = exchange.Finish();                     // the rest is final: wait for all
//
// Same result as Allreduce::Run: the buffer is cut into the same fixed buckets
// [k B, (k+1) B), B = allreduce options' bucket_floats, and each bucket is reduced by
// Allreduce::RunBucket with the same algorithm, so every float of the result has the
// same bits as after Run(data, n, step).
//
// Order: buckets are reduced from the last to the first on every rank, whatever order
// they become final in: every rank must call collectives in the same order, and the
// order in which ranges become final may differ between ranks (a rank with no samples
// finishes everything at once). Last-to-first is the order in which a backward pass
// finishes the gradients of parameters laid out in registration order. Each bucket is
// one collective operation (one op number), so all ranks of a generation must use
// overlapped exchange or none.
//
// Errors: the first bucket that fails ends the exchange (later buckets are not sent)
// and Finish returns its Status, e.g. Timeout with the communicator's stall report.
// The contents of the buffer are then unspecified.
//
// Bounds: every wait inside a bucket is bounded by the communicator (timeout_ms, with
// abort_check asked between slices). As a guard against a wait that ignores its bound,
// Finish also gives up when no bucket has completed for twice the communicator's
// timeout: it then makes CheckAbort() fail, which a communicator whose abort_check
// calls it notices within its poll interval, and returns Timeout.
//
// Threading: Start, MarkFinal and Finish are called by one producer thread. Between
// Start and the return of Finish the exchange thread owns the Allreduce and its
// Communicator: the producer must not use them, nor write a range after marking it
// final. Outside that window the exchange thread is idle. Nothing is allocated per
// exchange; the thread is started by the first Start.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "wla3/collective/allreduce.h"
#include "wla3/common/status.h"

namespace wla3::collective {

class OverlappedAllreduce {
 public:
  // `allreduce` (not owned) outlives this object.
  explicit OverlappedAllreduce(Allreduce* allreduce);
  // Ends the exchange thread. REQUIRES: no exchange in flight (Finish returned).
  ~OverlappedAllreduce();
  OverlappedAllreduce(const OverlappedAllreduce&) = delete;
  OverlappedAllreduce& operator=(const OverlappedAllreduce&) = delete;

  // Begins the exchange of data[0, n) for `step`; nothing is sent before a bucket is
  // final. REQUIRES: no exchange in flight.
  void Start(float* data, size_t n, uint64_t step);
  // data[begin, end) is final (the producer will not write it before Finish). Ranges
  // may arrive in any order; each float must be marked at most once per exchange.
  void MarkFinal(size_t begin, size_t end);
  // Marks everything not marked yet final and waits until every bucket is reduced or
  // one failed. Returns the first error (Timeout when the guard above gave up).
  Status Finish();

  // A Status to return from the communicator's abort_check: Cancelled while Finish's
  // guard is ending a stalled exchange, else Ok. Thread-safe.
  Status CheckAbort() const;

  size_t num_buckets(size_t n) const { return (n + bucket_floats_ - 1) / bucket_floats_; }
  // Of the last exchange: time the exchange thread spent inside RunBucket (sending,
  // receiving, summing, and waiting for peers). Unit: ms.
  double busy_ms() const { return busy_ms_; }
  // Of the last exchange, per bucket k: when its RunBucket began and ended
  // (MonotonicNanos); {0, 0} for a bucket not run. Valid after Finish returned.
  struct BucketSpan {
    int64_t begin_ns = 0, end_ns = 0;
  };
  const std::vector<BucketSpan>& bucket_spans() const { return spans_; }

 private:
  void ThreadMain();
  // True when a bucket became final.
  bool MarkLocked(size_t begin, size_t end);

  Allreduce* allreduce_;
  const size_t bucket_floats_;
  std::thread thread_;
  std::atomic<bool> abort_{false};

  std::mutex mu_;
  std::condition_variable cv_;  // both directions: work for the thread, progress back
  bool stop_ = false;
  bool in_flight_ = false;   // between Start and Finish's return
  bool done_ = true;         // the thread has finished the current exchange
  uint64_t generation_ = 0;  // counts Starts, so the thread sees each exactly once
  float* data_ = nullptr;
  size_t n_ = 0;
  uint64_t step_ = 0;
  std::vector<size_t> remaining_;  // per bucket: floats not yet final
  size_t completed_ = 0;           // buckets reduced so far in this exchange
  std::vector<BucketSpan> spans_;  // per bucket, of this exchange
  Status status_;
  double busy_ms_ = 0;
};

}  // namespace wla3::collective
