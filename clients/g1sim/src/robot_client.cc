#include "wla3/g1sim/robot_client.h"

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
#include <set>
#include <sstream>
#include <thread>

#include "chunk_inbox.h"
#include "robot_qos.h"
#include "wla3/common/clock.h"
#include "wla3/common/hash.h"
#include "wla3/common/log.h"
#include "wla3/dds/endpoint.h"
#include "wla3/dds/security.h"
#include "wla3/g1sim/episode_rules.h"
#include "wla3/g1sim/expert.h"
#include "wla3/g1sim/recorder.h"
#include "wla3/g1sim/sim.h"
#include "wla3/idl/robot_topics.h"
#include "wla3_idl/policyPubSubTypes.h"
#include "wla3_idl/robotPubSubTypes.h"

namespace wla3::g1sim {

namespace {

std::string DefaultRobotId() { return "g1sim-" + std::to_string(getpid()); }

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

namespace {

// One robot: owns the DDS endpoints and runs episodes one after another.
class Robot {
 public:
  Robot(dds::Participant& p, const RobotOptions& o, const std::atomic<bool>* stop)
      : participant_(p), o_(o), stop_(stop), inbox_(64) {
    if (o_.robot_id.empty()) o_.robot_id = DefaultRobotId();
  }

  Status Open() {
    const std::string obs_topic = idl::NamespacedTopic(o_.ns, kObservationTopic);
    const std::string result_topic = idl::NamespacedTopic(o_.ns, kEpisodeResultTopic);
    WLA3_ASSIGN_OR_RETURN(obs_writer_, dds::Writer<msg::ObservationPubSubType>::Create(
                                           participant_, obs_topic, ObservationQos(1)));
    WLA3_ASSIGN_OR_RETURN(result_writer_, dds::Writer<msg::EpisodeResultPubSubType>::Create(
                                              participant_, result_topic, EpisodeResultQos()));
    WLA3_ASSIGN_OR_RETURN(
        chunk_reader_,
        dds::Reader<msg::ActionChunkPubSubType>::Create(
            participant_, idl::NamespacedTopic(o_.ns, kActionChunkTopic), ChunkQos(),
            [this](const msg::ActionChunk& c, const dds::SampleMeta& m) { OnChunk(c, m); }));
    if (!o_.trust_identity.empty() && participant_.options().profile != "secure")
      return Status::InvalidArgument("trusting policy identity '" + o_.trust_identity +
                                     "' needs --profile secure (this "
                                     "participant runs '" +
                                     participant_.options().profile +
                                     "', where no participant is authenticated)");
    if (!o_.trust_service.empty()) {
      WLA3_ASSIGN_OR_RETURN(
          status_reader_,
          dds::Reader<msg::PolicyStatusPubSubType>::Create(
              participant_, idl::kPolicyStatusTopic, PolicyStatusQos(),
              [this](const msg::PolicyStatus& s, const dds::SampleMeta& m) { OnStatus(s, m); }));
    }
    if (!obs_writer_->WaitForReaders(1, Deadline::InMillis(o_.policy_timeout_ms)))
      return Status::Unavailable(
          "no policy subscribed to " + obs_topic + " on domain " +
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
                                 " subscriber(s) of " + result_topic + " within " +
                                 std::to_string(o_.policy_timeout_ms) + " ms (--result-readers)");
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
  // The participant part of a writer's GUID (its first 12 of 16 bytes).
  static std::string ParticipantOf(const std::string& writer_guid) {
    return writer_guid.substr(0, 24);
  }

  void OnStatus(const msg::PolicyStatus& s, const dds::SampleMeta& m) {
    if (s.service_id() != o_.trust_service) return;
    std::lock_guard<std::mutex> lock(trust_mu_);
    const std::string p = ParticipantOf(m.writer_guid);
    if (p == trusted_participant_) return;
    WLA3_LOG(kInfo, "g1sim") << "trusting policy service '" << o_.trust_service
                             << "' of participant " << p
                             << (trusted_participant_.empty()
                                     ? ""
                                     : " (it was " + trusted_participant_ + ")");
    trusted_participant_ = p;
  }

  // Whether the writer of a chunk is the policy service this robot trusts (RobotOptions).
  bool Trusted(const std::string& writer_guid) {
    const std::string p = ParticipantOf(writer_guid);
    if (!o_.trust_service.empty()) {
      std::lock_guard<std::mutex> lock(trust_mu_);
      if (p != trusted_participant_) return false;
    }
    if (!o_.trust_identity.empty()) {
      auto known = identity_checked_.find(p);
      if (known == identity_checked_.end()) {
        if (identity_checked_.size() >= 256) identity_checked_.clear();  // bounded
        known = identity_checked_.emplace(p, dds::GuidBelongsTo(p, o_.trust_identity)).first;
      }
      if (!known->second) return false;
    }
    return true;
  }

  void OnChunk(const msg::ActionChunk& c, const dds::SampleMeta& m) {
    // Runs on the listener thread: copy and hand off, nothing else.
    InboxChunk in;
    in.robot_id = c.robot_id();
    in.writer_guid = m.writer_guid;
    in.episode_id = c.episode_id();
    in.version = c.version();
    in.seq = c.seq();
    in.obs_seq = c.obs_seq();
    in.obs_stamp_ns = idl::NanosFromTime(c.obs_stamp());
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
    sent_[obs.seq()] = {step, MonotonicNanos()};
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
  int Absorb(std::vector<InboxChunk>& chunks, uint64_t episode_id, int64_t step, const Sim& sim,
             ActionQueue* queue, ChunkGate* gate, const ChunkLimits& limits, int* rejected) {
    int pushed = 0;
    *rejected = 0;
    for (InboxChunk& c : chunks) {
      // Not an answer at all: it does not count as a refused one (no request is repeated).
      if (!Trusted(c.writer_guid)) {
        ++counters_.rejected[static_cast<int>(ChunkReject::kUntrusted)];
        const std::string p = ParticipantOf(c.writer_guid);
        if (untrusted_logged_.size() < 64 && untrusted_logged_.insert(p).second)
          WLA3_LOG(kWarning, "g1sim")
              << "dropped a chunk for robot '" << c.robot_id << "' from participant " << p
              << ": not the trusted policy service ("
              << (o_.trust_service.empty() ? "" : "service '" + o_.trust_service + "'")
              << (o_.trust_service.empty() || o_.trust_identity.empty() ? "" : ", ")
              << (o_.trust_identity.empty() ? "" : "identity '" + o_.trust_identity + "'")
              << "); later ones from it are counted, not logged";
        continue;
      }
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
      // step; its age is measured on this robot's monotonic clock from the moment it sent
      // that observation: neither another host's clock nor a step of this one's wall
      // clock (the stamp in the message is wall time, for logs and replays) moves it.
      auto sent = sent_.find(c.obs_seq);
      if (sent == sent_.end() || sent->second.first != static_cast<int64_t>(c.obs_step)) {
        ++counters_.unknown_observation;
        continue;
      }
      // In lockstep the simulator waited for the answer: it is never late.
      const int64_t age_ms = o_.lockstep ? 0 : (MonotonicNanos() - sent->second.second) / 1000000;
      if (auto drop = gate->Admit(c.obs_seq, age_ms)) {
        ++counters_.rejected[static_cast<int>(*drop)];
        ++*rejected;
        WLA3_LOG(kInfo, "g1sim") << "dropped chunk " << c.seq << " (" << ChunkRejectName(*drop)
                                 << ", age " << age_ms << " ms)";
        continue;
      }
      const NativeVector state = sim.State();
      if (auto jump = CheckJumpFrom(*check.chunk, step, state.data(), limits)) {
        ++counters_.rejected[static_cast<int>(ChunkReject::kJump)];
        ++*rejected;
        WLA3_LOG(kInfo, "g1sim") << "rejected chunk " << c.seq << " (jump): " << *jump;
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
    limits.joint_dims = 2 * kArmJoints;
    limits.max_step_jump = o_.max_step_jump;
    limits.max_jump = o_.max_jump;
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
      if (Absorb(arrived, e->episode_id, t, *sim, &queue, &gate, limits, &rejected) > 0) {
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
  std::unique_ptr<dds::Reader<msg::PolicyStatusPubSubType>> status_reader_;
  std::mutex trust_mu_;
  std::string trusted_participant_;               // of trust_service's status; guarded by trust_mu_
  std::map<std::string, bool> identity_checked_;  // participant -> is trust_identity
  std::set<std::string> untrusted_logged_;        // participants already logged
  RobotCounters counters_;
  uint64_t obs_seq_ = 0;
  std::map<uint64_t, std::pair<int64_t, int64_t>> sent_;  // obs seq -> (step, sent, monotonic ns)
  msg::Observation obs_;
  CameraFrame frame_;
};

}  // namespace

Expected<RobotReport> RunRobot(dds::Participant& participant, const RobotOptions& options,
                               const std::atomic<bool>* stop) {
  WLA3_RETURN_IF_ERROR(options.Validate());
  Robot robot(participant, options, stop);
  WLA3_RETURN_IF_ERROR(robot.Open());
  return robot.RunAll();
}

}  // namespace wla3::g1sim
