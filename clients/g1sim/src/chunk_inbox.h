// The robot client's hand-off of received action chunks from the DDS listener thread to
// its control loop (robot_client.cc): the fields the robot needs, copied off the sample,
// in a queue of bounded length that drops its oldest entry when full and counts it.
//
// Thread-safety: Put() from the listener thread, Drain() and overflow() from the loop.
#pragma once

#include <array>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

#include "wla3/common/clock.h"
#include "wla3/g1sim/action_queue.h"  // kChunkHorizonMax, kChunkDimMax

namespace wla3::g1sim {

// The chunk fields the robot needs, copied off the listener thread.
struct InboxChunk {
  std::string robot_id;
  std::string writer_guid;  // SampleMeta::writer_guid: who wrote it
  uint64_t episode_id = 0;
  uint32_t version = 0;
  uint64_t seq = 0, obs_seq = 0;
  int64_t obs_stamp_ns = 0;
  uint32_t obs_step = 0;
  int horizon = 0, action_dim = 0;
  std::array<std::array<float, kChunkDimMax>, kChunkHorizonMax> actions{};
  std::array<std::array<bool, kChunkDimMax>, kChunkHorizonMax> valid{};
};

// Bounded hand-off from the DDS listener thread to the control loop.
class Inbox {
 public:
  explicit Inbox(size_t capacity) : capacity_(capacity) {}
  void Put(InboxChunk c) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (q_.size() >= capacity_) {
        q_.pop_front();
        ++overflow_;
      }
      q_.push_back(std::move(c));
    }
    cv_.notify_all();
  }
  // Moves everything queued into `out`; waits until `until` if nothing is.
  void Drain(std::vector<InboxChunk>* out, SteadyClock::time_point until) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_until(lock, until, [&] { return !q_.empty(); });
    while (!q_.empty()) {
      out->push_back(std::move(q_.front()));
      q_.pop_front();
    }
  }
  int64_t overflow() {
    std::lock_guard<std::mutex> lock(mu_);
    return overflow_;
  }

 private:
  size_t capacity_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<InboxChunk> q_;
  int64_t overflow_ = 0;
};

}  // namespace wla3::g1sim
