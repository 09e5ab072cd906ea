#include "wla3/collective/overlapped_allreduce.h"

#include <algorithm>
#include <chrono>
#include <string>

#include "wla3/common/check.h"
#include "wla3/common/clock.h"

namespace wla3::collective {

OverlappedAllreduce::OverlappedAllreduce(Allreduce* allreduce)
    : allreduce_(allreduce), bucket_floats_(allreduce->options().bucket_floats) {
  WLA3_CHECK(allreduce_ != nullptr);
}

OverlappedAllreduce::~OverlappedAllreduce() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    WLA3_CHECK(!in_flight_) << "OverlappedAllreduce destroyed with an exchange in flight";
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void OverlappedAllreduce::Start(float* data, size_t n, uint64_t step) {
  if (!thread_.joinable()) thread_ = std::thread(&OverlappedAllreduce::ThreadMain, this);
  {
    std::lock_guard<std::mutex> lock(mu_);
    WLA3_CHECK(!in_flight_) << "OverlappedAllreduce::Start before Finish";
    data_ = data;
    n_ = n;
    step_ = step;
    const size_t buckets = num_buckets(n);
    remaining_.resize(buckets);  // same n every step: no allocation after the first
    spans_.assign(buckets, {0, 0});
    for (size_t k = 0; k < buckets; ++k) {
      remaining_[k] = std::min(bucket_floats_, n - k * bucket_floats_);
    }
    completed_ = 0;
    status_ = Status::Ok();
    busy_ms_ = 0;
    abort_.store(false);
    done_ = false;
    in_flight_ = true;
    ++generation_;
  }
  cv_.notify_all();
}

bool OverlappedAllreduce::MarkLocked(size_t begin, size_t end) {
  bool completed_a_bucket = false;
  for (size_t k = begin / bucket_floats_; k * bucket_floats_ < end; ++k) {
    const size_t lo = std::max(begin, k * bucket_floats_);
    const size_t hi = std::min(end, (k + 1) * bucket_floats_);
    WLA3_CHECK_GE(remaining_[k], hi - lo) << "floats of bucket " << k << " marked final twice";
    remaining_[k] -= hi - lo;
    completed_a_bucket = completed_a_bucket || remaining_[k] == 0;
  }
  return completed_a_bucket;
}

void OverlappedAllreduce::MarkFinal(size_t begin, size_t end) {
  if (begin >= end) return;
  bool wake;
  {
    std::lock_guard<std::mutex> lock(mu_);
    WLA3_CHECK(in_flight_ && end <= n_) << "MarkFinal [" << begin << ", " << end << ") of " << n_;
    wake = MarkLocked(begin, end);
  }
  // Only a bucket that became final can be what the thread waits for.
  if (wake) cv_.notify_all();
}

Status OverlappedAllreduce::Finish() {
  std::unique_lock<std::mutex> lock(mu_);
  WLA3_CHECK(in_flight_) << "OverlappedAllreduce::Finish without Start";
  std::fill(remaining_.begin(), remaining_.end(), size_t{0});
  cv_.notify_all();
  const auto guard =
      std::chrono::milliseconds(2 * allreduce_->communicator()->options().timeout_ms);
  size_t seen = completed_;
  auto progress_at = SteadyClock::now();
  bool gave_up = false;
  while (!done_) {
    cv_.wait_until(lock, progress_at + guard);
    if (completed_ != seen) {
      seen = completed_;
      progress_at = SteadyClock::now();
    } else if (!done_ && SteadyClock::now() >= progress_at + guard) {
      // A bucket's waits should have ended by themselves long before this.
      gave_up = true;
      abort_.store(true);
      WLA3_CHECK(cv_.wait_for(lock, guard, [&] { return done_; }))
          << "the gradient exchange thread ignored its abort for " << guard.count() << " ms";
    }
  }
  in_flight_ = false;
  if (gave_up) {
    return Status::Timeout("gradient exchange of step " + std::to_string(step_) + ": no bucket " +
                           "completed for " + std::to_string(guard.count()) + " ms (" +
                           std::to_string(completed_) + " of " + std::to_string(remaining_.size()) +
                           " reduced): " + status_.ToString());
  }
  return status_;
}

Status OverlappedAllreduce::CheckAbort() const {
  if (abort_.load(std::memory_order_relaxed)) {
    return Status::Cancelled("gradient exchange abandoned: no progress");
  }
  return Status::Ok();
}

void OverlappedAllreduce::ThreadMain() {
  std::unique_lock<std::mutex> lock(mu_);
  uint64_t seen = 0;
  while (true) {
    cv_.wait(lock, [&] { return stop_ || generation_ != seen; });
    if (generation_ == seen) return;  // stop_ and no new exchange
    seen = generation_;
    Status status;
    int64_t busy_ns = 0;
    const size_t buckets = remaining_.size();
    for (size_t i = 0; i < buckets && status.ok(); ++i) {
      const size_t k = buckets - 1 - i;
      // Released by MarkFinal, or at the latest by Finish, which marks everything.
      cv_.wait(lock, [&] { return remaining_[k] == 0; });
      float* data = data_ + k * bucket_floats_;
      const size_t len = std::min(bucket_floats_, n_ - k * bucket_floats_);
      const uint64_t step = step_;
      lock.unlock();
      const int64_t t0 = MonotonicNanos();
      status = allreduce_->RunBucket(static_cast<uint32_t>(k), data, len, step);
      const int64_t t1 = MonotonicNanos();
      busy_ns += t1 - t0;
      lock.lock();
      spans_[k] = {t0, t1};
      ++completed_;
      cv_.notify_all();
    }
    status_ = status;
    busy_ms_ = busy_ns / 1e6;
    done_ = true;
    cv_.notify_all();
  }
}

}  // namespace wla3::collective
