#include "wla3/policy/engine.h"

#include <chrono>

#include "wla3/common/check.h"
#include "wla3/common/hash.h"
#include "wla3/common/log.h"
#include "wla3/policy/embodiment.h"

namespace wla3::policy {
namespace {

double Ms(int64_t ns) { return static_cast<double>(ns) / 1e6; }

// Seeds are a pure function of (service seed, robot, episode, observation) so that the
// same observation always gets the same chunk, whatever else the service is doing.
uint64_t ChunkSeed(uint64_t seed, const Observation& obs, uint32_t asks_again) {
  // A simulated episode (scene id set) draws its noise by scene and step, so that an
  // evaluation repeats exactly whichever robot, rank or run asks; a real robot's by
  // robot, episode and request. A simulated robot that asks for the same step again
  // (its last chunk was refused, and a robot in lockstep waits at that step) gets new
  // noise, counted from the first ask: the same noise would be refused again forever.
  if (!obs.scene_id.empty()) {
    const uint64_t step = obs.step;
    uint64_t h = Hash64(&step, sizeof(step), Hash64(obs.scene_id, seed));
    return asks_again == 0 ? h : Hash64(&asks_again, sizeof(asks_again), h);
  }
  uint64_t h = Hash64(obs.robot_id, seed);
  h = Hash64(&obs.episode_id, sizeof(obs.episode_id), h);
  return Hash64(&obs.seq, sizeof(obs.seq), h);
}

}  // namespace

int64_t SteadyNanos() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

int64_t WallNanos() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

Status EngineOptions::Validate() const {
  if (max_robots < 1) return Status::InvalidArgument("EngineOptions: max_robots must be >= 1");
  if (!(max_jump > 0)) return Status::InvalidArgument("EngineOptions: max_jump must be > 0");
  if (!(idle_forget_s > 0))
    return Status::InvalidArgument("EngineOptions: idle_forget_s must be > 0");
  if (!(max_step_jump > 0))
    return Status::InvalidArgument("EngineOptions: max_step_jump must be > 0");
  if (!(clamp_margin >= 0))
    return Status::InvalidArgument("EngineOptions: clamp_margin must be >= 0");
  return Status::Ok();
}

PolicyEngine::PolicyEngine(Policy& policy, const EngineOptions& options, EngineSink* sink)
    : policy_(policy), options_(options), sink_(sink), delay_(policy.metadata().fps) {
  WLA3_CHECK(options_.Validate().ok());
  WLA3_CHECK(sink_ != nullptr);
  const PolicyMetadata& m = policy_.metadata();
  const Embodiment* e = FindEmbodiment(m.embodiment);
  WLA3_CHECK(e != nullptr);
  WLA3_CHECK(m.action_dim == e->action_dim);
  limits_.low = e->low;
  limits_.high = e->high;
  limits_.joint_dims = e->joint_dims;
  limits_.max_jump = options_.max_jump;
  limits_.max_step_jump = options_.max_step_jump;
  limits_.clamp_margin = options_.clamp_margin;
  expected_dim_ = m.action_dim;
}

void PolicyEngine::Submit(Observation obs, int64_t received_ns, uint32_t route) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    ++totals_.observations;
    auto st = status_.find(obs.robot_id);
    if (st == status_.end()) {
      if (static_cast<int>(status_.size()) >= options_.max_robots) {
        // Make room by forgetting the longest-silent robot, if it is idle long enough.
        auto oldest = last_seen_ns_.end();
        for (auto it = last_seen_ns_.begin(); it != last_seen_ns_.end(); ++it)
          if (pending_.count(it->first) == 0 &&
              (oldest == last_seen_ns_.end() || it->second < oldest->second))
            oldest = it;
        if (oldest == last_seen_ns_.end() ||
            received_ns - oldest->second < static_cast<int64_t>(options_.idle_forget_s * 1e9)) {
          ++totals_.robots_refused;
          ++totals_.observations_refused_by_reason["too_many_robots"];
          return;
        }
        status_.erase(oldest->first);
        forgotten_.push_back(oldest->first);
        last_seen_ns_.erase(oldest);
      }
      st = status_.emplace(obs.robot_id, RobotStatus{}).first;
      st->second.robot_id = obs.robot_id;
      ++totals_.version;
    }
    RobotStatus& rs = st->second;
    last_seen_ns_[obs.robot_id] = received_ns;
    ++rs.observations;
    rs.episode_id = obs.episode_id;
    rs.last_obs_seq = obs.seq;
    auto it = pending_.find(obs.robot_id);
    if (it != pending_.end()) {
      ++rs.superseded;
      it->second = Pending{std::move(obs), received_ns, route};
    } else {
      order_.push_back(obs.robot_id);
      std::string id = obs.robot_id;
      pending_.emplace(std::move(id), Pending{std::move(obs), received_ns, route});
    }
  }
  cv_.notify_one();
}

void PolicyEngine::Wake() { cv_.notify_all(); }

void PolicyEngine::SetError(const std::string& robot, const Problem& p, bool bad_input) {
  std::lock_guard<std::mutex> lock(mu_);
  RobotStatus& rs = status_[robot];
  if (rs.ok || rs.error_code != p.code) ++totals_.version;
  rs.ok = false;
  rs.error_code = p.code;
  rs.error_detail = p.detail;
  if (bad_input) {
    ++rs.bad_observations;
    ++totals_.bad_observations;
    ++totals_.observations_refused_by_reason[p.code];
  } else if (p.code != "chunk_rejected") {
    ++totals_.failures_by_reason[p.code];
  }
}

void PolicyEngine::SetOk(const std::string& robot) {
  std::lock_guard<std::mutex> lock(mu_);
  RobotStatus& rs = status_[robot];
  if (!rs.ok) ++totals_.version;
  rs.ok = true;
  rs.error_code.clear();
  rs.error_detail.clear();
}

// The next robot's latest observation, in arrival order; false when none came before
// `deadline`. Robots forgotten meanwhile leave robots_ here, on the inference thread
// that owns it.
bool PolicyEngine::TakeNext(Deadline deadline, Pending* work) {
  std::unique_lock<std::mutex> lock(mu_);
  if (!cv_.wait_until(lock, deadline.at(), [&] { return !order_.empty(); })) return false;
  const std::string robot = order_.front();
  order_.pop_front();
  auto it = pending_.find(robot);
  WLA3_CHECK(it != pending_.end());
  *work = std::move(it->second);
  pending_.erase(it);
  for (const std::string& gone : forgotten_) robots_.erase(gone);
  forgotten_.clear();
  return true;
}

// A chunk the output checks refused: counted per robot and by reason, and the robot's
// status says why.
void PolicyEngine::CountRejected(const std::string& robot, const Problem& reject) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    RobotStatus& s = status_[robot];
    ++s.chunks_rejected;
    s.last_reject_reason = reject.code;
    ++totals_.chunks_rejected;
    ++totals_.chunks_rejected_by_reason[reject.code];
  }
  SetError(robot, Problem{"chunk_rejected", reject.code + ": " + reject.detail}, false);
}

bool PolicyEngine::ProcessOne(Deadline deadline) {
  Pending work;
  if (!TakeNext(deadline, &work)) return false;
  const Observation& obs = work.obs;
  const int64_t t_start = SteadyNanos();
  ChunkTimingRecord timing;
  timing.robot_id = obs.robot_id;
  timing.episode_id = obs.episode_id;
  timing.obs_seq = obs.seq;
  timing.queue_ms = Ms(t_start - work.received_ns);
  timing.flow_steps = policy_.metadata().flow_steps;

  if (auto bad = CheckObservation(obs, policy_.metadata())) {
    WLA3_LOG(kInfo, "policy") << "robot " << obs.robot_id << " observation " << obs.seq << ": "
                              << bad->code << ": " << bad->detail;
    SetError(obs.robot_id, *bad, /*bad_input=*/true);
    return true;
  }

  RobotState& rs = robots_[obs.robot_id];
  if (rs.episode_id != obs.episode_id) {
    // A new episode starts from scratch: nothing of the last episode's chunks applies.
    rs = RobotState{};
    rs.episode_id = obs.episode_id;
  }
  RtcGuide guide;
  const RtcGuide* guide_ptr = nullptr;
  if (options_.rtc && rs.has_prev &&
      MakeRtcGuide(rs.prev, rs.prev_obs_step, obs.step, delay_.Steps(), &guide)) {
    guide_ptr = &guide;
    timing.rtc_delay_steps = guide.delay_steps;
  }
  out_ = ChunkOut{};
  bool guided = false;
  if (int64_t{obs.step} == rs.asked_step) {
    ++rs.asks_again;
  } else {
    rs.asked_step = obs.step;
    rs.asks_again = 0;
  }
  Status st = policy_.Infer(obs, ChunkSeed(options_.seed, obs, rs.asks_again), guide_ptr, &out_,
                            &guided);
  if (st.ok() && guide_ptr != nullptr && !guided) {
    BlendGuide(*guide_ptr, &out_);
    guided = true;
  }
  timing.rtc_applied = guided;
  const int64_t t_inferred = SteadyNanos();
  timing.infer_ms = Ms(t_inferred - t_start);
  if (!st.ok()) {
    SetError(obs.robot_id, Problem{"inference_failed", st.ToString()}, false);
    return true;
  }

  const int clamped = ClampToLimits(&out_, limits_);
  if (clamped > 0) {
    std::lock_guard<std::mutex> lock(mu_);
    status_[obs.robot_id].values_clamped += static_cast<uint64_t>(clamped);
  }
  std::optional<Problem> reject = CheckChunk(out_, obs.state, limits_, expected_dim_);
  const int64_t t_checked = SteadyNanos();
  timing.check_ms = Ms(t_checked - t_inferred);
  if (reject) {
    WLA3_LOG(kInfo, "policy") << "robot " << obs.robot_id << ": chunk for observation " << obs.seq
                              << " rejected: " << reject->code << ": " << reject->detail;
    CountRejected(obs.robot_id, *reject);
    timing.rejected = true;
    timing.reject_reason = reject->code;
    timing.service_ms = Ms(t_checked - work.received_ns);
    sink_->PublishTiming(timing);
    return true;
  }

  ChunkHeader h;
  h.robot_id = obs.robot_id;
  h.episode_id = obs.episode_id;
  h.seq = ++rs.chunk_seq;
  h.obs_seq = obs.seq;
  h.obs_stamp_ns = obs.stamp_ns;
  h.obs_step = obs.step;
  h.route = work.route;
  Status pub = sink_->PublishChunk(h, out_);
  const int64_t t_written = SteadyNanos();
  timing.write_ms = Ms(t_written - t_checked);
  timing.service_ms = Ms(t_written - work.received_ns);
  timing.obs_age_ms = Ms(WallNanos() - obs.stamp_ns);
  if (!pub.ok()) {
    SetError(obs.robot_id, Problem{"publish_failed", pub.ToString()}, false);
    return true;
  }
  timing.chunk_seq = h.seq;
  delay_.Add(timing.service_ms);
  rs.has_prev = true;
  rs.prev = out_;
  rs.prev_obs_step = obs.step;
  {
    std::lock_guard<std::mutex> lock(mu_);
    ++status_[obs.robot_id].chunks_published;
    ++totals_.chunks_published;
    totals_.chunk_latency_ms.Observe(timing.service_ms);
  }
  SetOk(obs.robot_id);
  sink_->PublishTiming(timing);
  return true;
}

EngineSnapshot PolicyEngine::Snapshot() const {
  std::lock_guard<std::mutex> lock(mu_);
  EngineSnapshot s = totals_;
  for (const auto& [id, rs] : status_) s.robots.push_back(rs);
  return s;
}

}  // namespace wla3::policy
