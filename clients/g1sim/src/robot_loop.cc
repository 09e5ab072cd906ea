#include "wla3/g1sim/robot_loop.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <iomanip>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "wla3/common/clock.h"
#include "wla3/common/hash.h"
#include "wla3/common/log.h"
#include "wla3/dds/endpoint.h"
#include "wla3/g1sim/episode_rules.h"
#include "wla3/g1sim/expert.h"
#include "wla3/g1sim/recorder.h"
#include "wla3/g1sim/sim.h"
#include "wla3_idl/robotPubSubTypes.h"

namespace wla3::g1sim {
namespace msg = wla3_msgs::msg;

namespace {

// Chunk topic: one sample per answer, unkeyed and shared by every robot, so readers and
// the expert's writer keep a few samples: a chunk for one robot must not replace
// another robot's before it is taken (keep-last 1 per robot).
constexpr int kChunkHistory = 8;

msg::Time WallTime() {
  const int64_t ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count();
  msg::Time t;
  t.sec(static_cast<int32_t>(ns / 1000000000));
  t.nanosec(static_cast<uint32_t>(ns % 1000000000));
  return t;
}

int64_t TimeNanos(const msg::Time& t) {
  return static_cast<int64_t>(t.sec()) * 1000000000 + static_cast<int64_t>(t.nanosec());
}

int64_t WallNanosNow() { return TimeNanos(WallTime()); }

// The chunk fields the robot needs, copied off the listener thread.
struct InboxChunk {
  std::string robot_id;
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

std::string DefaultRobotId() { return "g1sim-" + std::to_string(getpid()); }

dds::TopicQos ObservationQos(int depth) {
  return {.reliable = false, .transient_local = false, .history_depth = depth};
}
dds::TopicQos ChunkQos(int depth) {
  return {.reliable = true, .transient_local = false, .history_depth = depth};
}
// Results are few and matter to whoever tabulates them: a reader that matches while the
// robot still runs gets every result of the run (readers ask for transient-local).
dds::TopicQos ResultQos() {
  return {.reliable = true, .transient_local = true, .history_depth = 64};
}
// The expert only reacts to results of live episodes; it does not want a robot's history.
dds::TopicQos LiveResultQos() {
  return {.reliable = true, .transient_local = false, .history_depth = 16};
}

// Lowers e->reach_error_m to the distance of the nearer hand from the object now.
void ObserveReach(const Sim& sim, RobotEpisode* e) {
  const Vec3 o = sim.ObjectPos();
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    Vec3 p;
    Quat q;
    sim.EndPose(arm, &p, &q);
    const double d = std::sqrt((p[0] - o[0]) * (p[0] - o[0]) + (p[1] - o[1]) * (p[1] - o[1]) +
                               (p[2] - o[2]) * (p[2] - o[2]));
    if (d < e->reach_error_m) e->reach_error_m = d, e->reach_arm = arm;
  }
}

}  // namespace

std::string SceneId(Task task, Setting setting, uint64_t seed) {
  return std::string(TaskName(task)) + "/" + std::string(SettingName(setting)) + "/" +
         std::to_string(seed);
}

Expected<SceneRef> ParseSceneId(const std::string& id) {
  const size_t a = id.find('/');
  const size_t b = a == std::string::npos ? a : id.find('/', a + 1);
  if (b == std::string::npos || id.find('/', b + 1) != std::string::npos)
    return Status::InvalidArgument("scene_id '" + id.substr(0, 80) + "' is not task/setting/seed");
  SceneRef r;
  WLA3_ASSIGN_OR_RETURN(r.task, ParseTask(id.substr(0, a)));
  WLA3_ASSIGN_OR_RETURN(r.setting, ParseSetting(id.substr(a + 1, b - a - 1)));
  const std::string seed = id.substr(b + 1);
  if (seed.empty() || seed.size() > 19 || seed.find_first_not_of("0123456789") != std::string::npos)
    return Status::InvalidArgument("scene_id '" + id.substr(0, 80) + "': bad seed");
  r.seed = std::stoull(seed);
  return r;
}

Status RobotOptions::Validate() const {
  if (tasks.empty() || settings.empty())
    return Status::InvalidArgument("RobotOptions: tasks and settings must not be empty");
  if (episodes < 1) return Status::InvalidArgument("RobotOptions: episodes must be >= 1");
  if (!(refill >= 0 && refill <= 1))
    return Status::InvalidArgument("RobotOptions: refill must be within 0..1");
  WLA3_RETURN_IF_ERROR(MakeBlendRule(blend).status());
  if (chunk_deadline_ms < 1)
    return Status::InvalidArgument("RobotOptions: chunk_deadline_ms must be >= 1");
  if (!(episode_timeout_s > 0))
    return Status::InvalidArgument("RobotOptions: episode_timeout_s must be > 0");
  if (max_steps < 1) return Status::InvalidArgument("RobotOptions: max_steps must be >= 1");
  if (success_hold < 1) return Status::InvalidArgument("RobotOptions: success_hold must be >= 1");
  if (policy_timeout_ms < 1)
    return Status::InvalidArgument("RobotOptions: policy_timeout_ms must be >= 1");
  if (result_readers < 0)
    return Status::InvalidArgument("RobotOptions: result_readers must be >= 0");
  if (!(rate_hz >= 0)) return Status::InvalidArgument("RobotOptions: rate_hz must be >= 0");
  if (lockstep && rate_hz > 0)
    return Status::InvalidArgument("RobotOptions: lockstep needs rate_hz 0 (it does not pace)");
  if (lockstep_latency < 0 || lockstep_latency >= kChunkHorizonMax)
    return Status::InvalidArgument("RobotOptions: lockstep_latency must be within 0..29 steps");
  if (video_episodes < 0)
    return Status::InvalidArgument("RobotOptions: video_episodes must be >= 0");
  if (!video_dir.empty()) WLA3_RETURN_IF_ERROR(video.Validate());
  if (!takeover_steps.empty() && takeover_dir.empty())
    return Status::InvalidArgument("RobotOptions: takeover_steps need a takeover_dir");
  if (!takeover_dir.empty()) {
    if (!lockstep)
      return Status::InvalidArgument(
          "RobotOptions: takeovers need lockstep (a takeover stalls the robot)");
    if (takeover_steps.empty())
      return Status::InvalidArgument("RobotOptions: takeover_dir needs takeover_steps");
    for (size_t i = 0; i < takeover_steps.size(); ++i) {
      const int k = takeover_steps[i];
      if (k < 1 || k >= max_steps)
        return Status::InvalidArgument("RobotOptions: takeover step " + std::to_string(k) +
                                       " is not within 1.." + std::to_string(max_steps - 1));
      if (i > 0 && k <= takeover_steps[i - 1])
        return Status::InvalidArgument("RobotOptions: takeover_steps must ascend (" +
                                       std::to_string(takeover_steps[i - 1]) + " then " +
                                       std::to_string(k) + ")");
    }
  }
  return render.Validate();
}

int64_t RobotCounters::rejected_total() const {
  int64_t n = 0;
  for (int64_t r : rejected) n += r;
  return n;
}

std::string RobotCounters::ToString() const {
  std::ostringstream s;
  s << "observations=" << observations << " chunks_received=" << chunks_received
    << " chunks_accepted=" << chunks_accepted << " rejected=" << rejected_total();
  for (int i = 0; i < kNumChunkRejects; ++i)
    s << " rejected_" << ChunkRejectName(static_cast<ChunkReject>(i)) << "=" << rejected[i];
  s << " other_robot=" << other_robot << " other_episode=" << other_episode
    << " unknown_observation=" << unknown_observation << " rerequested=" << rerequested
    << " inbox_overflow=" << inbox_overflow << " wait_ms=" << wait_ms;
  return s.str();
}

std::string RobotReport::SuccessTable() const {
  struct Row {
    uint64_t seed_min = UINT64_MAX, seed_max = 0;
    int n = 0, ok = 0;
  };
  std::map<std::pair<int, int>, Row> rows;
  for (const auto& e : episodes) {
    Row& r = rows[{static_cast<int>(e.task), static_cast<int>(e.setting)}];
    r.seed_min = std::min(r.seed_min, e.seed);
    r.seed_max = std::max(r.seed_max, e.seed);
    ++r.n;
    r.ok += e.success;
  }
  std::ostringstream s;
  s << "| task | setting | seeds | episodes | successes | success rate |\n"
    << "| --- | --- | --- | --- | --- | --- |\n";
  for (const auto& [key, r] : rows)
    s << "| " << TaskName(static_cast<Task>(key.first)) << " | "
      << SettingName(static_cast<Setting>(key.second)) << " | " << r.seed_min << "–" << r.seed_max
      << " | " << r.n << " | " << r.ok << " | " << std::fixed << std::setprecision(1)
      << 100.0 * r.ok / r.n << "% |\n";
  return s.str();
}

double RobotReport::MinTaskRate() const {
  std::map<int, std::pair<int, int>> per_task;
  for (const auto& e : episodes) {
    auto& [n, ok] = per_task[static_cast<int>(e.task)];
    ++n;
    ok += e.success;
  }
  double lo = per_task.empty() ? 0.0 : 1.0;
  for (const auto& [t, v] : per_task) lo = std::min(lo, static_cast<double>(v.second) / v.first);
  return lo;
}

namespace {

// One robot: owns the DDS endpoints and runs episodes one after another.
class Robot {
 public:
  Robot(dds::Participant& p, const RobotOptions& o, const std::atomic<bool>* stop)
      : participant_(p), o_(o), stop_(stop), inbox_(64) {
    if (o_.robot_id.empty()) o_.robot_id = DefaultRobotId();
  }

  Status Open() {
    WLA3_ASSIGN_OR_RETURN(obs_writer_, dds::Writer<msg::ObservationPubSubType>::Create(
                                           participant_, kObservationTopic, ObservationQos(1)));
    WLA3_ASSIGN_OR_RETURN(result_writer_, dds::Writer<msg::EpisodeResultPubSubType>::Create(
                                              participant_, kEpisodeResultTopic, ResultQos()));
    WLA3_ASSIGN_OR_RETURN(
        chunk_reader_,
        dds::Reader<msg::ActionChunkPubSubType>::Create(
            participant_, kActionChunkTopic, ChunkQos(kChunkHistory),
            [this](const msg::ActionChunk& c, const dds::SampleMeta&) { OnChunk(c); }));
    if (!obs_writer_->WaitForReaders(1, Deadline::InMillis(o_.policy_timeout_ms)))
      return Status::Unavailable(
          "no policy subscribed to " + std::string(kObservationTopic) + " on domain " +
          std::to_string(participant_.options().domain) + " within " +
          std::to_string(o_.policy_timeout_ms) +
          " ms (start one, e.g. wla3-g1sim expert-serve, on the same --domain and --profile)");
    // The policy's chunk writer is matched once it answers; give discovery of the
    // reverse direction a moment so the first answer is not lost.
    chunk_reader_->WaitForWriters(
        1, Deadline::InMillis(std::min<int64_t>(o_.policy_timeout_ms, 2000)));
    if (o_.result_readers > 0 && !result_writer_->WaitForReaders(
                                     o_.result_readers, Deadline::InMillis(o_.policy_timeout_ms)))
      return Status::Unavailable("fewer than " + std::to_string(o_.result_readers) +
                                 " subscriber(s) of " + std::string(kEpisodeResultTopic) +
                                 " within " + std::to_string(o_.policy_timeout_ms) +
                                 " ms (--result-readers)");
    return Status::Ok();
  }

  Expected<RobotReport> RunAll() {
    RobotReport report;
    const uint64_t id_base =
        (static_cast<uint64_t>(WallMillis()) << 12) ^ (static_cast<uint64_t>(getpid()) << 40);
    uint64_t index = 0;
    for (Task t : o_.tasks)
      for (Setting s : o_.settings)
        for (int i = 0; i < o_.episodes; ++i) {
          if (stop_ && stop_->load()) return Status::Cancelled("run stopped by a signal");
          RobotEpisode e;
          e.task = t, e.setting = s, e.seed = o_.seed + i, e.episode_id = id_base + ++index;
          if (!o_.video_dir.empty() && i < o_.video_episodes)
            e.video = RolloutVideoName(t, s, e.seed);
          WLA3_RETURN_IF_ERROR(RunEpisode(&e));
          WLA3_RETURN_IF_ERROR(PublishResult(e));
          std::cout << "episode robot " << o_.robot_id << " task " << TaskName(t) << " setting "
                    << SettingName(s) << " seed " << e.seed << " success " << (e.success ? 1 : 0)
                    << " steps " << e.steps << " reason " << e.reason << " grasp_step "
                    << e.grasp_step << " reach_m " << e.reach_error_m << " reach_arm "
                    << ArmName(e.reach_arm) << " scene_arm " << ArmName(e.scene_arm)
                    << " state_hash " << std::hex << e.state_hash << std::dec
                    << (e.video.empty() ? "" : " video " + e.video);
          if (!o_.takeover_dir.empty())
            std::cout << " takeovers " << e.takeovers << " takeover_successes "
                      << e.takeover_successes << " takeovers_unplanned " << e.takeovers_unplanned;
          std::cout << std::endl;
          report.episodes.push_back(e);
        }
    counters_.inbox_overflow = inbox_.overflow();
    // Results are reliable: let them reach the readers before the process exits. The
    // bound only costs time when a reader is slow to acknowledge (a loaded host).
    (void)result_writer_->WaitForAcknowledgments(Deadline::InMillis(5000));
    report.counters = counters_;
    return report;
  }

 private:
  void OnChunk(const msg::ActionChunk& c) {
    // Runs on the listener thread: copy and hand off, nothing else.
    InboxChunk in;
    in.robot_id = c.robot_id();
    in.episode_id = c.episode_id();
    in.version = c.version();
    in.seq = c.seq();
    in.obs_seq = c.obs_seq();
    in.obs_stamp_ns = TimeNanos(c.obs_stamp());
    in.obs_step = c.obs_step();
    in.horizon = c.horizon();
    in.action_dim = c.action_dim();
    in.actions = c.actions();
    in.valid = c.valid();
    inbox_.Put(std::move(in));
  }

  Status PublishObservation(Sim& sim, Renderer& renderer, int64_t step, const std::string& scene,
                            const std::string& instruction, uint64_t episode_id) {
    msg::Observation& obs = obs_;
    obs.version(1);
    obs.robot_id(o_.robot_id);
    obs.episode_id(episode_id);
    obs.seq(++obs_seq_);
    obs.stamp(WallTime());
    obs.step(static_cast<uint32_t>(step));
    obs.embodiment(std::string(EmbodimentProfile(Family::kG1)));
    obs.instruction(instruction);
    obs.scene_id(scene);
    auto& images = obs.images();
    images.clear();
    for (const auto& cam : CameraNames()) {
      WLA3_RETURN_IF_ERROR(renderer.Render(cam, Family::kG1, &frame_));
      msg::Image img;
      img.camera(cam);
      img.height(frame_.height);
      img.width(frame_.width);
      img.encoding("rgb8");
      img.data(frame_.rgb);
      images.push_back(std::move(img));
      if (!frame_.depth_mm.empty()) {
        msg::Image d;
        d.camera(cam);
        d.height(frame_.height);
        d.width(frame_.width);
        d.encoding("16UC1");
        auto& bytes = d.data();
        bytes.resize(frame_.depth_mm.size() * 2);
        for (size_t i = 0; i < frame_.depth_mm.size(); ++i) {
          bytes[2 * i] = static_cast<uint8_t>(frame_.depth_mm[i] & 0xff);
          bytes[2 * i + 1] = static_cast<uint8_t>(frame_.depth_mm[i] >> 8);
        }
        images.push_back(std::move(d));
      }
    }
    const NativeVector s = sim.State();
    obs.state(std::vector<float>(s.begin(), s.end()));
    const auto extra = sim.ExtraState();
    obs.extra_state(std::vector<float>(extra.begin(), extra.end()));
    WLA3_RETURN_IF_ERROR(obs_writer_->Write(obs));
    ++counters_.observations;
    sent_[obs.seq()] = {step, TimeNanos(obs.stamp())};
    while (sent_.size() > 256) sent_.erase(sent_.begin());
    return Status::Ok();
  }

  Status PublishResult(const RobotEpisode& e) {
    msg::EpisodeResult r;
    r.version(1);
    r.robot_id(o_.robot_id);
    r.episode_id(e.episode_id);
    r.task(std::string(TaskName(e.task)));
    r.setting(std::string(SettingName(e.setting)));
    r.seed(e.seed);
    r.success(e.success);
    r.steps(static_cast<uint32_t>(e.steps));
    r.reason(e.reason);
    r.stamp(WallTime());
    return result_writer_->Write(r).WithContext("episode result");
  }

  // Checks and queues what arrived; returns how many chunks were pushed. `rejected`
  // counts this episode's chunks that failed the checks or the gate.
  int Absorb(std::vector<InboxChunk>& chunks, uint64_t episode_id, int64_t step, ActionQueue* queue,
             ChunkGate* gate, const ChunkLimits& limits, int* rejected) {
    int pushed = 0;
    *rejected = 0;
    for (InboxChunk& c : chunks) {
      if (c.robot_id != o_.robot_id) {
        ++counters_.other_robot;
        continue;
      }
      ++counters_.chunks_received;
      if (c.episode_id != episode_id) {
        ++counters_.other_episode;
        continue;
      }
      ChunkView v;
      v.version = c.version;
      v.seq = c.seq;
      v.obs_seq = c.obs_seq;
      v.obs_step = c.obs_step;
      v.horizon = c.horizon;
      v.action_dim = c.action_dim;
      v.actions = &c.actions;
      v.valid = &c.valid;
      ChunkCheck check = CheckChunk(v, limits);
      if (!check.chunk) {
        ++counters_.rejected[static_cast<int>(check.reason)];
        ++*rejected;
        WLA3_LOG(kInfo, "g1sim") << "rejected chunk " << c.seq << " ("
                                 << ChunkRejectName(check.reason) << "): " << check.detail;
        continue;
      }
      // The chunk must name an observation this robot sent, with that observation's
      // step; its age is measured from the stamp this robot put on it.
      auto sent = sent_.find(c.obs_seq);
      if (sent == sent_.end() || sent->second.first != static_cast<int64_t>(c.obs_step)) {
        ++counters_.unknown_observation;
        continue;
      }
      // In lockstep the simulator waited for the answer: it is never late.
      const int64_t age_ms = o_.lockstep ? 0 : (WallNanosNow() - sent->second.second) / 1000000;
      if (auto drop = gate->Admit(c.obs_seq, age_ms)) {
        ++counters_.rejected[static_cast<int>(*drop)];
        ++*rejected;
        WLA3_LOG(kInfo, "g1sim") << "dropped chunk " << c.seq << " (" << ChunkRejectName(*drop)
                                 << ", age " << age_ms << " ms)";
        continue;
      }
      gate->Accepted(c.obs_seq);
      queue->Push(*check.chunk, step);
      ++counters_.chunks_accepted;
      ++pushed;
    }
    chunks.clear();
    return pushed;
  }

  Status RunEpisode(RobotEpisode* e) {
    SimOptions so;
    so.model.render_width = o_.render.width;
    so.model.render_height = o_.render.height;
    RolloutVideoOptions vo = o_.video;
    vo.head_pixels = o_.render.width;
    if (!e->video.empty()) so.model = VideoModelOptions(vo, o_.render);
    WLA3_ASSIGN_OR_RETURN(auto sim,
                          Sim::Create(MakeScene(e->task, e->setting, Family::kG1, e->seed), so));
    Settle(*sim);
    e->scene_arm = sim->scene().arm;
    e->reach_error_m = std::numeric_limits<double>::infinity();
    ObserveReach(*sim, e);
    WLA3_ASSIGN_OR_RETURN(auto renderer, Renderer::Create(*sim, o_.render));
    std::unique_ptr<RolloutVideo> video;
    std::string caption_head;
    if (!e->video.empty()) {
      WLA3_ASSIGN_OR_RETURN(video, RolloutVideo::Open(*sim, o_.video_dir + "/" + e->video, vo));
      caption_head = std::string(TaskName(e->task)) + " / " + std::string(SettingName(e->setting)) +
                     " / seed " + std::to_string(e->seed) + " / step ";
      WLA3_RETURN_IF_ERROR(video->AddFrame(caption_head + "0"));
    }
    WLA3_ASSIGN_OR_RETURN(auto blend, MakeBlendRule(o_.blend));
    ActionQueue queue(kNativeDim, std::move(blend));
    ChunkGate gate(o_.chunk_deadline_ms);
    ChunkLimits limits;
    limits.dim = kNativeDim;
    limits.low.assign(sim->Low().begin(), sim->Low().end());
    limits.high.assign(sim->High().begin(), sim->High().end());
    const std::string scene = SceneId(e->task, e->setting, e->seed);
    const std::string instruction = Instruction(e->task, e->seed);
    sent_.clear();

    const auto start = SteadyClock::now();
    auto episode_end =
        start + std::chrono::milliseconds(static_cast<int64_t>(o_.episode_timeout_s * 1000));
    size_t next_takeover = 0;
    auto last_progress = start;  // last accepted chunk (or the start)
    bool outstanding = false;
    bool answer_rejected = false;  // a chunk came for the outstanding request and was refused
    SteadyClock::time_point request_time{};
    int64_t request_step = 0;
    std::vector<InboxChunk> arrived;
    int64_t t = 0;
    SuccessHold success(o_.success_hold);
    e->reason = "step_limit";
    while (t < o_.max_steps) {
      if (stop_ && stop_->load()) return Status::Cancelled("run stopped by a signal");
      const auto now = SteadyClock::now();
      if (now >= episode_end) {
        e->reason = "timeout";
        break;
      }
      // In lockstep an answer is taken at the step it is due (or when the queue is empty,
      // which happens at the same step in every run), never earlier.
      const bool due = !o_.lockstep || !outstanding || t >= request_step + o_.lockstep_latency ||
                       queue.Remaining(t) == 0;
      if (due) inbox_.Drain(&arrived, now);
      int rejected = 0;
      if (Absorb(arrived, e->episode_id, t, &queue, &gate, limits, &rejected) > 0) {
        last_progress = now;
        outstanding = false;
        answer_rejected = false;
      } else if (rejected > 0 && outstanding) {
        answer_rejected = true;
      }
      // A refused answer is asked for again soon rather than after the whole deadline
      // (the robot would idle for it); not at once, so that a policy that answers every
      // request badly is not answered with a request storm.
      const bool retry = outstanding && answer_rejected &&
                         now - request_time >= std::chrono::milliseconds(kRetryAfterRejectMs);
      if (queue.NeedsRefill(t, o_.refill) &&
          (!outstanding || retry ||
           now - request_time > std::chrono::milliseconds(o_.chunk_deadline_ms))) {
        WLA3_RETURN_IF_ERROR(
            PublishObservation(*sim, *renderer, t, scene, instruction, e->episode_id));
        if (retry) ++counters_.rerequested;
        outstanding = true;
        answer_rejected = false;
        request_time = now;
        request_step = t;
      }
      // In lockstep the robot waits at the step an answer is due; otherwise it acts on
      // while the policy computes.
      std::optional<std::vector<double>> a;
      if (!(o_.lockstep && outstanding && t >= request_step + o_.lockstep_latency))
        a = queue.Pop(t);
      if (!a) {
        // The queue ran dry (or an answer is awaited): the simulated robot waits
        // (bounded) for the next chunk.
        if (now - last_progress > std::chrono::milliseconds(o_.policy_timeout_ms))
          return Status::Unavailable("no usable action chunk for robot '" + o_.robot_id +
                                     "' within " + std::to_string(o_.policy_timeout_ms) +
                                     " ms at step " + std::to_string(t) + " of " + scene + " (" +
                                     counters_.ToString() + ")");
        const auto until =
            std::min({now + std::chrono::milliseconds(50), episode_end,
                      request_time + std::chrono::milliseconds(o_.chunk_deadline_ms + 1)});
        const auto w0 = SteadyClock::now();
        inbox_.Drain(&arrived, until);
        counters_.wait_ms +=
            std::chrono::duration_cast<std::chrono::milliseconds>(SteadyClock::now() - w0).count();
        continue;
      }
      NativeVector act{};
      std::copy(a->begin(), a->end(), act.begin());
      sim->Step(act);
      ++t;
      if (video) WLA3_RETURN_IF_ERROR(video->AddFrame(caption_head + std::to_string(t)));
      if (e->grasp_step < 0 && (sim->Grasped(Arm::kLeft) || sim->Grasped(Arm::kRight)))
        e->grasp_step = static_cast<int>(t);
      if (e->grasp_step < 0) ObserveReach(*sim, e);
      if (success.Observe(sim->TaskSuccess())) {
        e->success = true;
        e->reason = "success";
        break;
      }
      if (next_takeover < o_.takeover_steps.size() && t == o_.takeover_steps[next_takeover]) {
        ++next_takeover;
        const auto t0 = SteadyClock::now();
        WLA3_RETURN_IF_ERROR(Takeover(*sim, so, static_cast<int>(t), e));
        // The robot stood still meanwhile: the bounds are for the policy's time.
        const auto spent = SteadyClock::now() - t0;
        episode_end += spent;
        last_progress += spent;
        request_time += spent;
      }
      if (o_.rate_hz > 0)
        std::this_thread::sleep_until(
            start + std::chrono::nanoseconds(static_cast<int64_t>(t * 1e9 / o_.rate_hz)));
    }
    e->steps = static_cast<int>(t);
    const NativeVector state = sim->State();
    e->state_hash = Hash64(state.data(), sizeof(state));
    if (video) {
      // One second on the outcome, so that a viewer sees how it ended.
      const std::string end = caption_head + std::to_string(t) + ": " +
                              (e->success ? std::string("success") : "failed (" + e->reason + ")");
      for (int i = 0; i < static_cast<int>(vo.fps); ++i)
        WLA3_RETURN_IF_ERROR(video->AddFrame(end, e->success ? 1 : -1));
      video->Close();
    }
    return Status::Ok();
  }

  // Runs the expert from a copy of `sim` at policy step `step` and writes its recording.
  Status Takeover(const Sim& sim, const SimOptions& so, int step, RobotEpisode* e) {
    WLA3_ASSIGN_OR_RETURN(auto copy, Sim::Create(sim.scene(), so));
    WLA3_RETURN_IF_ERROR(copy->CopyStateFrom(sim));
    EpisodeOptions eo;
    eo.task = e->task;
    eo.setting = e->setting;
    eo.family = Family::kG1;
    eo.seed = e->seed;
    eo.render = o_.render;
    // The takeover's own bound, a recording's (the plan is about 260 steps), whatever the
    // policy episode's.
    eo.max_steps = EpisodeOptions{}.max_steps;
    eo.success_hold = o_.success_hold;
    eo.takeover_step = step;
    data::Episode rec;
    Expected<EpisodeOutcome> out = RunExpertFrom(*copy, eo, &rec);
    if (out.status().code() == Code::kFailedPrecondition) {
      // The policy left the object where the acting arm cannot reach it: no correction
      // to record from here.
      ++e->takeovers_unplanned;
      return Status::Ok();
    }
    WLA3_RETURN_IF_ERROR(out.status());
    const std::string path =
        o_.takeover_dir + "/" + TakeoverFileName(e->task, e->setting, e->seed, step);
    WLA3_RETURN_IF_ERROR(data::WriteEpisode(path, rec));
    ++e->takeovers;
    if (out->success) ++e->takeover_successes;
    return Status::Ok();
  }

  dds::Participant& participant_;
  RobotOptions o_;
  const std::atomic<bool>* stop_;
  Inbox inbox_;
  std::unique_ptr<dds::Writer<msg::ObservationPubSubType>> obs_writer_;
  std::unique_ptr<dds::Writer<msg::EpisodeResultPubSubType>> result_writer_;
  std::unique_ptr<dds::Reader<msg::ActionChunkPubSubType>> chunk_reader_;
  RobotCounters counters_;
  uint64_t obs_seq_ = 0;
  std::map<uint64_t, std::pair<int64_t, int64_t>> sent_;  // obs seq -> (step, stamp ns)
  msg::Observation obs_;
  CameraFrame frame_;
};

}  // namespace

std::string TakeoverFileName(Task task, Setting setting, uint64_t seed, int step) {
  // The recording's own name with the takeover step before the extension.
  EpisodeOptions o;
  o.task = task, o.setting = setting, o.family = Family::kG1, o.seed = seed;
  std::string name = EpisodeFileName(o);
  return name.insert(name.size() - 3, "_t" + std::to_string(step));
}

std::string RolloutVideoName(Task task, Setting setting, uint64_t seed) {
  return std::string(TaskName(task)) + "_" + std::string(SettingName(setting)) + "_" +
         std::to_string(seed) + ".mp4";
}

Expected<RobotReport> RunRobot(dds::Participant& participant, const RobotOptions& options,
                               const std::atomic<bool>* stop) {
  WLA3_RETURN_IF_ERROR(options.Validate());
  Robot robot(participant, options, stop);
  WLA3_RETURN_IF_ERROR(robot.Open());
  return robot.RunAll();
}

// ---------------------------------------------------------------------------------------
// The scripted expert as a policy.

Status ExpertServeOptions::Validate() const {
  if (!(noise >= 0)) return Status::InvalidArgument("ExpertServeOptions: noise must be >= 0");
  if (horizon < 1 || horizon > kChunkHorizonMax)
    return Status::InvalidArgument("ExpertServeOptions: horizon must be within 1..30");
  if (max_robots < 1) return Status::InvalidArgument("ExpertServeOptions: max_robots must be >= 1");
  if (max_answers < 0)
    return Status::InvalidArgument("ExpertServeOptions: max_answers must be >= 0");
  return Status::Ok();
}

namespace {

// What the expert reads of an observation (the images are not needed).
struct PendingObs {
  std::string robot_id, scene_id;
  uint64_t episode_id = 0, seq = 0;
  msg::Time stamp;
  uint32_t step = 0;
};

struct Session {
  uint64_t episode_id = 0;
  std::string scene_id;
  std::unique_ptr<Expert> expert;  // null: the scene could not be planned
  uint64_t chunk_seq = 0;
  int64_t last_used = 0;
};

class ExpertServer {
 public:
  ExpertServer(dds::Participant& p, const ExpertServeOptions& o) : participant_(p), o_(o) {}

  Status Open() {
    WLA3_ASSIGN_OR_RETURN(chunk_writer_,
                          dds::Writer<msg::ActionChunkPubSubType>::Create(
                              participant_, kActionChunkTopic, ChunkQos(kChunkHistory)));
    WLA3_ASSIGN_OR_RETURN(
        obs_reader_, dds::Reader<msg::ObservationPubSubType>::Create(
                         participant_, kObservationTopic, ObservationQos(kChunkHistory),
                         [this](const msg::Observation& o, const dds::SampleMeta&) { OnObs(o); }));
    WLA3_ASSIGN_OR_RETURN(result_reader_, dds::Reader<msg::EpisodeResultPubSubType>::Create(
                                              participant_, kEpisodeResultTopic, LiveResultQos(),
                                              [this](const msg::EpisodeResult& r,
                                                     const dds::SampleMeta&) { OnResult(r); }));
    return Status::Ok();
  }

  Expected<ExpertServeCounters> Run(const std::atomic<bool>& stop) {
    std::cout << "expert-serve ready on domain " << participant_.options().domain << std::endl;
    while (!stop.load() && (o_.max_answers == 0 || counters_.answered < o_.max_answers)) {
      std::vector<PendingObs> work;
      std::vector<std::string> finished;
      {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait_for(lock, std::chrono::milliseconds(50),
                     [&] { return !pending_.empty() || !finished_.empty(); });
        for (auto& [robot, obs] : pending_) work.push_back(std::move(obs));
        pending_.clear();
        finished.swap(finished_);
      }
      for (const auto& line : finished) std::cout << line << std::endl;
      for (const PendingObs& obs : work) Answer(obs);
    }
    std::lock_guard<std::mutex> lock(mu_);
    return counters_;
  }

 private:
  void OnObs(const msg::Observation& o) {
    PendingObs p;
    p.robot_id = o.robot_id();
    p.scene_id = o.scene_id();
    p.episode_id = o.episode_id();
    p.seq = o.seq();
    p.stamp = o.stamp();
    p.step = o.step();
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++counters_.observations;
      // Keep only the newest observation per robot: an older one is already stale.
      auto it = pending_.find(p.robot_id);
      if (it == pending_.end() && pending_.size() >= static_cast<size_t>(o_.max_robots) * 2) return;
      pending_[p.robot_id] = std::move(p);
    }
    cv_.notify_all();
  }

  void OnResult(const msg::EpisodeResult& r) {
    std::ostringstream line;
    line << "result robot " << r.robot_id() << " episode " << r.episode_id() << " task " << r.task()
         << " setting " << r.setting() << " seed " << r.seed() << " success "
         << (r.success() ? 1 : 0) << " steps " << r.steps() << " reason " << r.reason();
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++counters_.results;
      finished_.push_back(line.str());
      done_.push_back({r.robot_id(), r.episode_id()});
    }
    cv_.notify_all();
  }

  Session* SessionFor(const PendingObs& obs) {
    {
      // Episodes that reported a result free their session.
      std::lock_guard<std::mutex> lock(mu_);
      for (const auto& [robot, episode] : done_) {
        auto it = sessions_.find(robot);
        if (it != sessions_.end() && it->second.episode_id == episode) sessions_.erase(it);
      }
      done_.clear();
    }
    Session& s = sessions_[obs.robot_id];
    s.last_used = ++clock_;
    if (s.episode_id == obs.episode_id && s.scene_id == obs.scene_id && s.expert) return &s;
    if (s.episode_id == obs.episode_id && s.scene_id == obs.scene_id && !s.expert) return nullptr;
    s = Session{};
    s.episode_id = obs.episode_id;
    s.scene_id = obs.scene_id;
    s.last_used = clock_;
    if (sessions_.size() > static_cast<size_t>(o_.max_robots)) {
      auto oldest = sessions_.end();
      for (auto it = sessions_.begin(); it != sessions_.end(); ++it)
        if (it->first != obs.robot_id &&
            (oldest == sessions_.end() || it->second.last_used < oldest->second.last_used))
          oldest = it;
      if (oldest != sessions_.end()) sessions_.erase(oldest);
    }
    Session& fresh = sessions_[obs.robot_id];
    auto ref = ParseSceneId(obs.scene_id);
    if (!ref.ok()) {
      WLA3_LOG(kWarning, "expert-serve")
          << "robot " << obs.robot_id << ": " << ref.status().ToString();
      return nullptr;
    }
    // Rebuild the robot's scene from its seed, settle it as the robot did, and plan.
    auto sim = Sim::Create(MakeScene(ref->task, ref->setting, Family::kG1, ref->seed), {});
    if (!sim.ok()) {
      WLA3_LOG(kWarning, "expert-serve") << sim.status().ToString();
      return nullptr;
    }
    Settle(**sim);
    ExpertOptions eo;
    eo.seed = ref->seed;
    eo.noise = o_.noise;
    auto expert = Expert::Plan(**sim, eo);
    if (!expert.ok()) {
      WLA3_LOG(kWarning, "expert-serve") << obs.scene_id << ": " << expert.status().ToString();
      return nullptr;
    }
    fresh.expert = std::move(*expert);
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++counters_.plans;
    }
    WLA3_LOG(kInfo, "expert-serve")
        << "robot " << obs.robot_id << " episode " << obs.episode_id << ": planned " << obs.scene_id
        << " (" << fresh.expert->size() << " steps)";
    return &fresh;
  }

  void Answer(const PendingObs& obs) {
    Session* s = SessionFor(obs);
    if (s == nullptr) {
      std::lock_guard<std::mutex> lock(mu_);
      ++counters_.bad_scene;
      return;
    }
    msg::ActionChunk& c = chunk_;
    c.version(1);
    c.robot_id(obs.robot_id);
    c.episode_id(obs.episode_id);
    c.seq(++s->chunk_seq);
    c.obs_seq(obs.seq);
    c.obs_stamp(obs.stamp);
    c.obs_step(obs.step);
    c.horizon(static_cast<uint16_t>(o_.horizon));
    c.action_dim(static_cast<uint16_t>(kNativeDim));
    auto& actions = c.actions();
    auto& valid = c.valid();
    for (auto& row : actions) row.fill(0.f);
    for (auto& row : valid) row.fill(false);
    for (int i = 0; i < o_.horizon; ++i) {
      // Any step past the plan (even a garbage one) holds the plan's last action.
      const int64_t t = std::min<int64_t>(static_cast<int64_t>(obs.step) + i, 1 << 30);
      const NativeVector& a = s->expert->At(static_cast<int>(t)).action;
      for (int j = 0; j < kNativeDim; ++j) {
        actions[i][j] = static_cast<float>(a[j]);
        valid[i][j] = true;
      }
    }
    c.latents_valid(false);
    c.stamp(WallTime());
    if (Status st = chunk_writer_->Write(c); !st.ok()) {
      WLA3_LOG(kWarning, "expert-serve") << "chunk for " << obs.robot_id << ": " << st.ToString();
      return;
    }
    std::lock_guard<std::mutex> lock(mu_);
    ++counters_.answered;
  }

  dds::Participant& participant_;
  ExpertServeOptions o_;
  std::unique_ptr<dds::Writer<msg::ActionChunkPubSubType>> chunk_writer_;
  std::unique_ptr<dds::Reader<msg::ObservationPubSubType>> obs_reader_;
  std::unique_ptr<dds::Reader<msg::EpisodeResultPubSubType>> result_reader_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, PendingObs> pending_;           // by robot id
  std::vector<std::string> finished_;                   // result lines to print
  std::vector<std::pair<std::string, uint64_t>> done_;  // (robot, episode) ended
  ExpertServeCounters counters_;
  std::map<std::string, Session> sessions_;  // worker thread only
  int64_t clock_ = 0;
  msg::ActionChunk chunk_;
};

}  // namespace

Expected<ExpertServeCounters> ServeExpert(dds::Participant& participant,
                                          const ExpertServeOptions& options,
                                          const std::atomic<bool>& stop) {
  WLA3_RETURN_IF_ERROR(options.Validate());
  ExpertServer server(participant, options);
  WLA3_RETURN_IF_ERROR(server.Open());
  return server.Run(stop);
}

}  // namespace wla3::g1sim
