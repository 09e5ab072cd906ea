#include "wla3/policy/server.h"

#include <unistd.h>

#include <iostream>
#include <memory>
#include <set>
#include <vector>

#include "wla3/common/check.h"
#include "wla3/common/log.h"
#include "wla3/dds/endpoint.h"
#include "wla3/http/prometheus.h"
#include "wla3/http/server.h"
#include "wla3/idl/robot_qos.h"
#include "wla3/idl/robot_time.h"
#include "wla3/policy/embodiment.h"
#include "wla3/policy/metrics_page.h"
#include "wla3/policy/observation_sample.h"
#include "wla3_idl/policyPubSubTypes.h"
#include "wla3_idl/robotPubSubTypes.h"

namespace wla3::policy {
namespace msg = wla3_msgs::msg;

namespace {

// The robot topics' observation bound holds the largest frames this service accepts: three
// cameras of kMaxCameraSize² pixels at up to 4 bytes each, and room for the rest.
static_assert(int64_t{3} * kMaxCameraSize * kMaxCameraSize * 4 + (int64_t{1} << 20) <=
                  idl::kObservationMaxBytes,
              "robot_qos.h kObservationMaxBytes is smaller than the largest observation "
              "wla3-policy accepts");

// The chunk topic is unkeyed and shared by every robot: the writer keeps a few samples so
// that one robot's chunk does not replace another's before it is delivered (keep-last 1
// per robot in effect; docs/topics.md).

std::string DefaultServiceId() {
  char host[256] = {0};
  ::gethostname(host, sizeof(host) - 1);
  return "wla3-policy-" + std::string(host) + "-" + std::to_string(::getpid());
}

using ChunkWriter = dds::Writer<msg::ActionChunkPubSubType>;

// Publishes each chunk on the chunk writer of its route (the namespace its observation
// came from).
class DdsSink final : public EngineSink {
 public:
  DdsSink(const std::vector<std::unique_ptr<ChunkWriter>>& chunks,
          dds::Writer<msg::ChunkTimingPubSubType>& timing, std::string service_id)
      : chunks_(chunks), timing_(timing), service_id_(std::move(service_id)) {}

  Status PublishChunk(const ChunkHeader& h, const ChunkOut& c) override {
    msg::ActionChunk& m = chunk_;
    m.version(1);
    m.robot_id(h.robot_id);
    m.episode_id(h.episode_id);
    m.seq(h.seq);
    m.obs_seq(h.obs_seq);
    m.obs_stamp(idl::TimeFromNanos(h.obs_stamp_ns));
    m.obs_step(h.obs_step);
    m.horizon(static_cast<uint16_t>(c.horizon));
    m.action_dim(static_cast<uint16_t>(c.action_dim));
    m.actions() = c.actions;
    m.valid() = c.valid;
    m.latents() = c.latents;
    m.latents_valid(c.latents_valid);
    m.stamp(idl::TimeFromNanos(WallNanos()));
    ++published_;
    WLA3_CHECK(h.route < chunks_.size()) << "chunk route " << h.route;
    return chunks_[h.route]->Write(m).WithContext("action chunk for " + h.robot_id);
  }

  void PublishTiming(const ChunkTimingRecord& r) override {
    msg::ChunkTiming& t = timing_msg_;
    t.version(1);
    t.service_id(service_id_);
    t.robot_id(r.robot_id);
    t.episode_id(r.episode_id);
    t.chunk_seq(r.chunk_seq);
    t.obs_seq(r.obs_seq);
    t.queue_ms(r.queue_ms);
    t.infer_ms(r.infer_ms);
    t.check_ms(r.check_ms);
    t.write_ms(r.write_ms);
    t.service_ms(r.service_ms);
    t.obs_age_ms(r.obs_age_ms);
    t.flow_steps(static_cast<uint16_t>(r.flow_steps));
    t.rtc_applied(r.rtc_applied);
    t.rtc_delay_steps(static_cast<uint16_t>(r.rtc_delay_steps));
    t.rejected(r.rejected);
    t.reject_reason(r.reject_reason);
    t.stamp_ns(WallNanos());
    // Timing is best effort: a lost record must never hold up a chunk.
    if (Status st = timing_.Write(t); !st.ok()) {
      WLA3_LOG(kDebug, "policy") << "chunk timing: " << st.ToString();
    }
  }

  int64_t published() const { return published_; }

 private:
  const std::vector<std::unique_ptr<ChunkWriter>>& chunks_;
  dds::Writer<msg::ChunkTimingPubSubType>& timing_;
  std::string service_id_;
  msg::ActionChunk chunk_;
  msg::ChunkTiming timing_msg_;
  int64_t published_ = 0;
};

void FillStatus(const PolicyMetadata& m, const OutputLimits& limits, const ServerOptions& o,
                const std::string& service_id, const EngineSnapshot& snap, msg::PolicyStatus* s) {
  s->version(1);
  s->service_id(service_id);
  s->policy_kind(m.kind);
  s->embodiment(m.embodiment);
  s->state_dim(static_cast<uint16_t>(m.state_dim));
  s->action_dim(static_cast<uint16_t>(m.action_dim));
  s->horizon(static_cast<uint16_t>(m.horizon));
  s->fps(static_cast<float>(m.fps));
  s->flow_steps(static_cast<uint16_t>(m.flow_steps));
  s->rtc(o.engine.rtc);
  s->cameras(m.cameras);
  s->image_height(static_cast<uint32_t>(m.image_height));
  s->image_width(static_cast<uint32_t>(m.image_width));
  s->checkpoint_path(m.checkpoint_path);
  s->checkpoint_hash(m.checkpoint_hash);
  s->state_mean(m.state_mean);
  s->state_std(m.state_std);
  s->action_mean(m.action_mean);
  s->action_std(m.action_std);
  s->action_low(limits.low);
  s->action_high(limits.high);
  s->max_jump(static_cast<float>(limits.max_jump));
  s->max_step_jump(static_cast<float>(limits.max_step_jump));
  s->clamp_margin(static_cast<float>(limits.clamp_margin));
  s->observations(snap.observations);
  s->chunks_published(snap.chunks_published);
  s->chunks_rejected(snap.chunks_rejected);
  s->bad_observations(snap.bad_observations);
  s->robots_refused(snap.robots_refused);
  std::vector<msg::PolicyRobotStatus> robots;
  robots.reserve(snap.robots.size());
  for (const RobotStatus& r : snap.robots) {
    msg::PolicyRobotStatus x;
    x.robot_id(r.robot_id);
    x.state(r.ok ? "ok" : "error");
    x.error_code(r.error_code);
    x.error_detail(r.error_detail);
    x.episode_id(r.episode_id);
    x.last_obs_seq(r.last_obs_seq);
    x.observations(r.observations);
    x.superseded(r.superseded);
    x.bad_observations(r.bad_observations);
    x.chunks_published(r.chunks_published);
    x.chunks_rejected(r.chunks_rejected);
    x.values_clamped(r.values_clamped);
    x.last_reject_reason(r.last_reject_reason);
    robots.push_back(std::move(x));
  }
  s->robots(std::move(robots));
  s->stamp_ns(WallNanos());
}

}  // namespace

Status ServerOptions::Validate() const {
  WLA3_RETURN_IF_ERROR(engine.Validate());
  if (status_period_ms < 10)
    return Status::InvalidArgument("ServerOptions: status_period_ms must be >= 10");
  if (max_chunks < 0) return Status::InvalidArgument("ServerOptions: max_chunks must be >= 0");
  if (!metrics_listen.empty()) WLA3_RETURN_IF_ERROR(http::ParseAddress(metrics_listen).status());
  if (namespaces.empty() || namespaces.size() > 64)
    return Status::InvalidArgument("ServerOptions: 1..64 namespaces, not " +
                                   std::to_string(namespaces.size()));
  std::set<std::string> seen;
  for (const std::string& ns : namespaces) {
    if (std::string why = idl::NamespaceProblem(ns); !why.empty())
      return Status::InvalidArgument("ServerOptions: namespace '" + ns + "' " + why);
    if (!seen.insert(idl::NormalNamespace(ns)).second)
      return Status::InvalidArgument("ServerOptions: namespace " + idl::NamespaceLabel(ns) +
                                     " is named twice");
  }
  return Status::Ok();
}

Expected<ServerCounters> RunPolicyServer(dds::Participant& participant, Policy& policy,
                                         const ServerOptions& options,
                                         const std::atomic<bool>& stop) {
  WLA3_RETURN_IF_ERROR(options.Validate());
  const PolicyMetadata& meta = policy.metadata();
  if (FindEmbodiment(meta.embodiment) == nullptr)
    return Status::InvalidArgument(
        "the policy serves embodiment '" + meta.embodiment +
        "', which this service does not know (known: " + KnownEmbodiments() + ")");
  const std::string service_id =
      options.service_id.empty() ? DefaultServiceId() : options.service_id;

  std::vector<std::unique_ptr<ChunkWriter>> chunk_writers;
  for (const std::string& ns : options.namespaces) {
    WLA3_ASSIGN_OR_RETURN(
        auto w, ChunkWriter::Create(participant, idl::NamespacedTopic(ns, kActionChunkTopic),
                                    idl::ChunkQos()));
    chunk_writers.push_back(std::move(w));
  }
  WLA3_ASSIGN_OR_RETURN(auto timing_writer,
                        dds::Writer<msg::ChunkTimingPubSubType>::Create(
                            participant, kChunkTimingTopic, idl::ChunkTimingQos()));
  WLA3_ASSIGN_OR_RETURN(auto status_writer,
                        dds::Writer<msg::PolicyStatusPubSubType>::Create(
                            participant, kPolicyStatusTopic, idl::PolicyStatusQos()));
  DdsSink sink(chunk_writers, *timing_writer, service_id);
  PolicyEngine engine(policy, options.engine, &sink);
  // Each reader keeps the last kRobotHistory observations (docs/topics.md); the engine
  // then keeps only the newest per robot, and remembers which namespace to answer in.
  std::vector<std::unique_ptr<dds::Reader<msg::ObservationPubSubType>>> obs_readers;
  std::string served;
  for (size_t i = 0; i < options.namespaces.size(); ++i) {
    const uint32_t route = static_cast<uint32_t>(i);
    WLA3_ASSIGN_OR_RETURN(
        auto r, dds::Reader<msg::ObservationPubSubType>::Create(
                    participant, idl::NamespacedTopic(options.namespaces[i], kObservationTopic),
                    idl::ObservationQos(idl::kRobotHistory),
                    [&engine, route](const msg::Observation& s, const dds::SampleMeta&) {
                      engine.Submit(FromSample(s), SteadyNanos(), route);
                    }));
    obs_readers.push_back(std::move(r));
    served += (served.empty() ? "" : ",") + idl::NamespaceLabel(options.namespaces[i]);
  }

  // Stopped before the engine goes: its handler reads the engine's snapshot.
  http::Server metrics_server;
  std::string metrics_url;
  if (!options.metrics_listen.empty()) {
    WLA3_ASSIGN_OR_RETURN(http::Address address, http::ParseAddress(options.metrics_listen));
    metrics_server.Get("/metrics", [&engine, &meta, service_id](const http::Request&) {
      http::Response r = http::Text(RenderPolicyMetrics(engine.Snapshot(), service_id, meta));
      r.content_type = http::kPrometheusContentType;
      return r;
    });
    WLA3_RETURN_IF_ERROR(metrics_server.Start(address));
    metrics_url = " metrics http://" + address.host + ":" + std::to_string(metrics_server.port()) +
                  "/metrics";
  }

  ServerCounters counters;
  msg::PolicyStatus status;
  auto publish_status = [&](const EngineSnapshot& snap) {
    FillStatus(meta, engine.limits(), options, service_id, snap, &status);
    if (Status st = status_writer->Write(status); !st.ok()) {
      WLA3_LOG(kWarning, "policy") << "status: " << st.ToString();
    } else {
      ++counters.status_published;
    }
  };
  EngineSnapshot snap = engine.Snapshot();
  publish_status(snap);
  uint64_t published_version = snap.version;
  std::cout << "wla3-policy ready: service " << service_id << " policy " << meta.kind
            << " embodiment " << meta.embodiment << " horizon " << meta.horizon << " flow_steps "
            << meta.flow_steps << " rtc " << (options.engine.rtc ? "on" : "off") << " namespaces "
            << served << " domain " << participant.options().domain << metrics_url << std::endl;

  auto next_status = SteadyClock::now() + std::chrono::milliseconds(options.status_period_ms);
  while (!stop.load()) {
    engine.ProcessOne(Deadline::InMillis(50));
    snap = engine.Snapshot();
    const auto now = SteadyClock::now();
    if (snap.version != published_version || now >= next_status) {
      publish_status(snap);
      published_version = snap.version;
      next_status = now + std::chrono::milliseconds(options.status_period_ms);
    }
    if (options.max_chunks > 0 && static_cast<int64_t>(snap.chunks_published) >= options.max_chunks)
      break;
  }
  // Let the last chunks and the final status reach their readers before the endpoints go.
  obs_readers.clear();
  metrics_server.Stop();
  snap = engine.Snapshot();
  publish_status(snap);
  for (auto& w : chunk_writers) (void)w->WaitForAcknowledgments(Deadline::InMillis(1000));
  (void)status_writer->WaitForAcknowledgments(Deadline::InMillis(1000));
  counters.snapshot = snap;
  return counters;
}

}  // namespace wla3::policy
