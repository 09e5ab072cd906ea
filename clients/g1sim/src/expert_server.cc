#include "wla3/g1sim/expert_server.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "robot_qos.h"
#include "wla3/common/log.h"
#include "wla3/dds/endpoint.h"
#include "wla3/g1sim/action_queue.h"
#include "wla3/g1sim/episode_rules.h"
#include "wla3/g1sim/expert.h"
#include "wla3/g1sim/sim.h"
#include "wla3/idl/robot_topics.h"
#include "wla3_idl/policyPubSubTypes.h"
#include "wla3_idl/robotPubSubTypes.h"

namespace wla3::g1sim {

Status ExpertServeOptions::Validate() const {
  if (!(noise >= 0)) return Status::InvalidArgument("ExpertServeOptions: noise must be >= 0");
  if (horizon < 1 || horizon > kChunkHorizonMax)
    return Status::InvalidArgument("ExpertServeOptions: horizon must be within 1..30");
  if (max_robots < 1) return Status::InvalidArgument("ExpertServeOptions: max_robots must be >= 1");
  if (max_answers < 0)
    return Status::InvalidArgument("ExpertServeOptions: max_answers must be >= 0");
  if (std::string why = idl::NamespaceProblem(ns); !why.empty())
    return Status::InvalidArgument("ExpertServeOptions: namespace '" + ns + "' " + why);
  return Status::Ok();
}

namespace {

std::string DefaultServiceId() {
  char host[256] = {0};
  ::gethostname(host, sizeof(host) - 1);
  return "expert-serve-" + std::string(host) + "-" + std::to_string(::getpid());
}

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
    WLA3_ASSIGN_OR_RETURN(
        chunk_writer_,
        dds::Writer<msg::ActionChunkPubSubType>::Create(
            participant_, idl::NamespacedTopic(o_.ns, kActionChunkTopic), ChunkQos()));
    WLA3_ASSIGN_OR_RETURN(
        obs_reader_, dds::Reader<msg::ObservationPubSubType>::Create(
                         participant_, idl::NamespacedTopic(o_.ns, kObservationTopic),
                         ObservationQos(kRobotHistory),
                         [this](const msg::Observation& o, const dds::SampleMeta&) { OnObs(o); }));
    WLA3_ASSIGN_OR_RETURN(
        result_reader_,
        dds::Reader<msg::EpisodeResultPubSubType>::Create(
            participant_, idl::NamespacedTopic(o_.ns, kEpisodeResultTopic), LiveEpisodeResultQos(),
            [this](const msg::EpisodeResult& r, const dds::SampleMeta&) { OnResult(r); }));
    WLA3_ASSIGN_OR_RETURN(status_writer_,
                          dds::Writer<wla3_msgs::msg::PolicyStatusPubSubType>::Create(
                              participant_, idl::kPolicyStatusTopic, PolicyStatusQos()));
    wla3_msgs::msg::PolicyStatus s;
    s.version(1);
    s.service_id(o_.service_id.empty() ? DefaultServiceId() : o_.service_id);
    s.policy_kind("scripted-expert");
    s.embodiment(std::string(EmbodimentProfile(Family::kG1)));
    s.state_dim(kNativeDim);
    s.action_dim(kNativeDim);
    s.horizon(static_cast<uint16_t>(o_.horizon));
    s.fps(30);
    s.stamp_ns(std::chrono::duration_cast<std::chrono::nanoseconds>(
                   std::chrono::system_clock::now().time_since_epoch())
                   .count());
    return status_writer_->Write(s).WithContext("policy status");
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
  std::unique_ptr<dds::Writer<wla3_msgs::msg::PolicyStatusPubSubType>> status_writer_;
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
