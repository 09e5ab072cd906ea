#include "wla3/cli/topic_command.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <memory>
#include <ostream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "wla3/cli/cli.h"
#include "wla3/common/clock.h"
#include "wla3/dds/endpoint.h"
#include "wla3/idl/robot_qos.h"
#include "wla3/idl/robot_topics.h"
#include "wla3_idl/policyPubSubTypes.h"
#include "wla3_idl/robotPubSubTypes.h"

namespace wla3::cli {
namespace {

using json = nlohmann::ordered_json;
namespace msg = wla3_msgs::msg;

json TimeJson(const msg::Time& t) { return {{"sec", t.sec()}, {"nanosec", t.nanosec()}}; }

json ToJson(const msg::Observation& s) {
  json images = json::array();
  for (const msg::Image& im : s.images())
    images.push_back({{"camera", im.camera()},
                      {"height", im.height()},
                      {"width", im.width()},
                      {"encoding", im.encoding()},
                      {"bytes", im.data().size()}});
  return {{"version", s.version()},
          {"robot_id", s.robot_id()},
          {"episode_id", s.episode_id()},
          {"seq", s.seq()},
          {"stamp", TimeJson(s.stamp())},
          {"step", s.step()},
          {"embodiment", s.embodiment()},
          {"instruction", s.instruction()},
          {"images", images},
          {"state", s.state()},
          {"extra_state", s.extra_state()},
          {"scene_id", s.scene_id()}};
}

// The chunk's valid rows and columns only (horizon x action_dim); an entry the mask
// marks invalid is null.
json ToJson(const msg::ActionChunk& s) {
  const int rows = std::min<int>(s.horizon(), 30), cols = std::min<int>(s.action_dim(), 32);
  json actions = json::array(), latents = json::array();
  for (int i = 0; i < rows; ++i) {
    json row = json::array(), lrow = json::array();
    for (int j = 0; j < cols; ++j)
      row.push_back(s.valid()[i][j] ? json(s.actions()[i][j]) : json(nullptr));
    for (int j = 0; j < 32 && s.latents_valid(); ++j) lrow.push_back(s.latents()[i][j]);
    actions.push_back(row);
    if (s.latents_valid()) latents.push_back(lrow);
  }
  json j = {{"version", s.version()},       {"robot_id", s.robot_id()},
            {"episode_id", s.episode_id()}, {"seq", s.seq()},
            {"obs_seq", s.obs_seq()},       {"obs_stamp", TimeJson(s.obs_stamp())},
            {"obs_step", s.obs_step()},     {"stamp", TimeJson(s.stamp())},
            {"horizon", s.horizon()},       {"action_dim", s.action_dim()},
            {"actions", actions},           {"latents_valid", s.latents_valid()}};
  if (s.latents_valid()) j["latents"] = latents;
  return j;
}

json ToJson(const msg::EpisodeResult& s) {
  return {{"version", s.version()},       {"robot_id", s.robot_id()},
          {"episode_id", s.episode_id()}, {"task", s.task()},
          {"setting", s.setting()},       {"seed", s.seed()},
          {"success", s.success()},       {"steps", s.steps()},
          {"reason", s.reason()},         {"stamp", TimeJson(s.stamp())}};
}

json ToJson(const msg::PolicyStatus& s) {
  json robots = json::array();
  for (const msg::PolicyRobotStatus& r : s.robots())
    robots.push_back({{"robot_id", r.robot_id()},
                      {"state", r.state()},
                      {"error_code", r.error_code()},
                      {"error_detail", r.error_detail()},
                      {"episode_id", r.episode_id()},
                      {"last_obs_seq", r.last_obs_seq()},
                      {"observations", r.observations()},
                      {"superseded", r.superseded()},
                      {"bad_observations", r.bad_observations()},
                      {"chunks_published", r.chunks_published()},
                      {"chunks_rejected", r.chunks_rejected()},
                      {"values_clamped", r.values_clamped()},
                      {"last_reject_reason", r.last_reject_reason()}});
  return {{"version", s.version()},
          {"service_id", s.service_id()},
          {"policy_kind", s.policy_kind()},
          {"embodiment", s.embodiment()},
          {"state_dim", s.state_dim()},
          {"action_dim", s.action_dim()},
          {"horizon", s.horizon()},
          {"fps", s.fps()},
          {"flow_steps", s.flow_steps()},
          {"rtc", s.rtc()},
          {"cameras", s.cameras()},
          {"image_height", s.image_height()},
          {"image_width", s.image_width()},
          {"checkpoint_path", s.checkpoint_path()},
          {"checkpoint_hash", s.checkpoint_hash()},
          {"state_mean", s.state_mean()},
          {"state_std", s.state_std()},
          {"action_mean", s.action_mean()},
          {"action_std", s.action_std()},
          {"action_low", s.action_low()},
          {"action_high", s.action_high()},
          {"max_jump", s.max_jump()},
          {"max_step_jump", s.max_step_jump()},
          {"clamp_margin", s.clamp_margin()},
          {"observations", s.observations()},
          {"chunks_published", s.chunks_published()},
          {"chunks_rejected", s.chunks_rejected()},
          {"bad_observations", s.bad_observations()},
          {"robots_refused", s.robots_refused()},
          {"robots", robots},
          {"stamp_ns", s.stamp_ns()}};
}

json ToJson(const msg::ChunkTiming& s) {
  return {{"version", s.version()},
          {"service_id", s.service_id()},
          {"robot_id", s.robot_id()},
          {"episode_id", s.episode_id()},
          {"chunk_seq", s.chunk_seq()},
          {"obs_seq", s.obs_seq()},
          {"queue_ms", s.queue_ms()},
          {"infer_ms", s.infer_ms()},
          {"check_ms", s.check_ms()},
          {"write_ms", s.write_ms()},
          {"service_ms", s.service_ms()},
          {"obs_age_ms", s.obs_age_ms()},
          {"flow_steps", s.flow_steps()},
          {"rtc_applied", s.rtc_applied()},
          {"rtc_delay_steps", s.rtc_delay_steps()},
          {"rejected", s.rejected()},
          {"reject_reason", s.reject_reason()},
          {"stamp_ns", s.stamp_ns()}};
}

// A reader on one topic (and, for list, a writer that never writes, to count the
// topic's readers), behind one interface for every type.
class Probe {
 public:
  virtual ~Probe() = default;
  virtual std::string type_name() const = 0;
  virtual int writers() const = 0;
  virtual int readers() const = 0;
  // Takes the next sample, waiting until `deadline`; false when none came. Its JSON goes
  // to *out unless out is null (hz counts arrivals and converts nothing).
  virtual bool Next(Deadline deadline, json* out) = 0;
};

template <typename PubSub>
class TypedProbe final : public Probe {
 public:
  // topic_qos: the topic's own (robot_qos.h), whose sample bound every endpoint of the
  // type shares; history: ask for what writers keep for late joiners.
  static Expected<std::unique_ptr<Probe>> Open(dds::Participant& p, const std::string& topic,
                                               const dds::TopicQos& topic_qos, bool history,
                                               bool count_readers) {
    auto probe = std::unique_ptr<TypedProbe>(new TypedProbe());
    // Readers ask for the least a writer may offer, so that they match every writer;
    // reliable transient-local where the writer keeps the last samples for late joiners.
    const dds::TopicQos reader_qos = {.reliable = history,
                                      .transient_local = history,
                                      .history_depth = 64,
                                      .max_sample_bytes = topic_qos.max_sample_bytes};
    WLA3_ASSIGN_OR_RETURN(probe->reader_, dds::Reader<PubSub>::Create(p, topic, reader_qos));
    if (count_readers) {
      // Offers the most, so that every reader matches it; it never writes.
      WLA3_ASSIGN_OR_RETURN(probe->writer_, dds::Writer<PubSub>::Create(
                                                p, topic,
                                                {.reliable = true,
                                                 .transient_local = true,
                                                 .history_depth = 1,
                                                 .max_sample_bytes = topic_qos.max_sample_bytes}));
    }
    return std::unique_ptr<Probe>(std::move(probe));
  }
  std::string type_name() const override { return PubSub().getName(); }
  // The probe's own writer and reader match each other (one participant, compatible
  // QoS; Fast DDS matches endpoints of one participant when they are created), so each
  // count leaves that match out.
  int writers() const override {
    return std::max(0, reader_->matched_writers() - (writer_ ? 1 : 0));
  }
  int readers() const override {
    return writer_ ? std::max(0, writer_->matched_readers() - 1) : -1;
  }
  bool Next(Deadline deadline, json* out) override {
    typename PubSub::type sample;
    if (!reader_->TakeWait(&sample, deadline)) return false;
    if (out != nullptr) *out = ToJson(sample);
    return true;
  }

 private:
  TypedProbe() = default;
  std::unique_ptr<dds::Reader<PubSub>> reader_;
  std::unique_ptr<dds::Writer<PubSub>> writer_;
};

struct KnownTopic {
  const char* name;
  // The topic's QoS as its writers use it (robot_qos.h): transient-local writers keep
  // samples for late joiners; the sample bound is the type's.
  dds::TopicQos qos;
  Expected<std::unique_ptr<Probe>> (*open)(dds::Participant&, const std::string&,
                                           const dds::TopicQos&, bool, bool);
};

const std::vector<KnownTopic>& Topics() {
  static const std::vector<KnownTopic> topics = {
      {idl::kObservationTopic, idl::ObservationQos(1),
       &TypedProbe<msg::ObservationPubSubType>::Open},
      {idl::kActionChunkTopic, idl::ChunkQos(), &TypedProbe<msg::ActionChunkPubSubType>::Open},
      {idl::kEpisodeResultTopic, idl::EpisodeResultQos(),
       &TypedProbe<msg::EpisodeResultPubSubType>::Open},
      {idl::kPolicyStatusTopic, idl::PolicyStatusQos(),
       &TypedProbe<msg::PolicyStatusPubSubType>::Open},
      {idl::kChunkTimingTopic, idl::ChunkTimingQos(),
       &TypedProbe<msg::ChunkTimingPubSubType>::Open},
  };
  return topics;
}

// The reader of `topic` ("rt/wla3/observations", or without "rt/" as a ROS 2 node writes
// it: "/wla3/observations"), or of a robot topic under a namespace
// ("rt/g1a/wla3/observations", "/g1a/wla3/observations"). `late_history`: also the
// samples its writers keep for late joiners (echo), not only new ones (hz). Errors:
// NotFound naming the known topics.
Expected<std::unique_ptr<Probe>> OpenProbe(dds::Participant& p, std::string topic,
                                           bool late_history) {
  if (topic.rfind("/", 0) == 0) topic = "rt" + topic;
  for (const KnownTopic& t : Topics())
    if (topic == t.name)
      return t.open(p, t.name, t.qos, t.qos.transient_local && late_history, false);
  // rt/NS/wla3/LEAF: the robot topic rt/wla3/LEAF in namespace NS, with its QoS.
  if (const std::string base = idl::BaseOfNamespacedTopic(topic); !base.empty())
    for (const KnownTopic& t : Topics())
      if (base == t.name)
        return t.open(p, topic, t.qos, t.qos.transient_local && late_history, false);
  std::string known;
  for (const std::string& t : KnownTopics()) known += (known.empty() ? "" : ", ") + t;
  return Status::NotFound("unknown topic '" + topic + "' (known: " + known +
                          "; the first three also under a namespace NS as rt/NS/wla3/...)");
}

std::chrono::nanoseconds Seconds(double s) {
  return std::chrono::nanoseconds(static_cast<int64_t>(s * 1e9));
}

Status CheckWindow(const char* what, double s) {
  if (!(s > 0) || s > 86400)
    return Status::InvalidArgument(std::string(what) + " must be within (0, 86400] s");
  return Status::Ok();
}

// Writes "wla3 topic COMMAND: WHY" to err; returns `code`.
int Refuse(std::ostream& err, const char* command, const std::string& why,
           int code = kExitRefused) {
  err << "wla3 topic " << command << ": " << why << "\n";
  return code;
}

// What echo and hz say when nothing came within `s` seconds.
int NothingCame(std::ostream& err, const char* command, const std::string& topic, double s,
                const Probe& probe) {
  std::ostringstream why;
  why << "no sample on " << topic << " within " << s << " s (" << probe.writers()
      << " writers matched)";
  return Refuse(err, command, why.str(), kExitUnavailable);
}

}  // namespace

std::vector<std::string> KnownTopics() {
  std::vector<std::string> names;
  for (const KnownTopic& t : Topics()) names.push_back(t.name);
  return names;
}

int TopicList(dds::Participant& participant, const TopicOptions& o, std::ostream& out,
              std::ostream& err) {
  if (Status s = CheckWindow("--window-s", o.window_s); !s.ok())
    return Refuse(err, "list", s.message());
  std::vector<std::unique_ptr<Probe>> probes;
  for (const KnownTopic& t : Topics()) {
    Expected<std::unique_ptr<Probe>> p =
        t.open(participant, t.name, t.qos, t.qos.transient_local, true);
    if (!p.ok()) return Refuse(err, "list", p.status().message(), ExitCodeFor(p.status()));
    probes.push_back(std::move(*p));
  }
  // Discovery is asynchronous: counts are what was found within the window.
  std::this_thread::sleep_for(Seconds(o.window_s));
  json rows = json::array();
  for (size_t i = 0; i < probes.size(); ++i)
    rows.push_back({{"topic", Topics()[i].name},
                    {"type", probes[i]->type_name()},
                    {"writers", probes[i]->writers()},
                    {"readers", probes[i]->readers()}});
  if (o.json) {
    out << json{{"window_s", o.window_s}, {"topics", rows}}.dump() << "\n";
    return kExitOk;
  }
  for (const json& r : rows)
    out << std::left << std::setw(26) << r["topic"].get<std::string>() << " " << std::setw(44)
        << r["type"].get<std::string>() << " writers " << r["writers"].get<int>() << "  readers "
        << r["readers"].get<int>() << "\n";
  return kExitOk;
}

int TopicEcho(dds::Participant& participant, const std::string& topic, const TopicOptions& o,
              std::ostream& out, std::ostream& err) {
  if (Status s = CheckWindow("--timeout-s", o.timeout_s); !s.ok())
    return Refuse(err, "echo", s.message());
  if (o.count < 0) return Refuse(err, "echo", "--count must be >= 0");
  Expected<std::unique_ptr<Probe>> probe = OpenProbe(participant, topic, true);
  if (!probe.ok()) return Refuse(err, "echo", probe.status().message());
  const Deadline end = Deadline::In(Seconds(o.timeout_s));
  int printed = 0;
  json sample;
  while ((o.count == 0 || printed < o.count) && (*probe)->Next(end, &sample)) {
    out << sample.dump() << "\n" << std::flush;
    ++printed;
  }
  return printed > 0 ? kExitOk : NothingCame(err, "echo", topic, o.timeout_s, **probe);
}

int TopicHz(dds::Participant& participant, const std::string& topic, const TopicOptions& o,
            std::ostream& out, std::ostream& err) {
  if (Status s = CheckWindow("--window-s", o.window_s); !s.ok())
    return Refuse(err, "hz", s.message());
  Expected<std::unique_ptr<Probe>> probe = OpenProbe(participant, topic, false);
  if (!probe.ok()) return Refuse(err, "hz", probe.status().message());
  // Arrival times on this host, as `ros2 topic hz` measures: the rate a subscriber sees.
  const Deadline end = Deadline::In(Seconds(o.window_s));
  std::vector<double> arrivals_s;
  const auto start = SteadyClock::now();
  while ((*probe)->Next(end, nullptr))
    arrivals_s.push_back(std::chrono::duration<double>(SteadyClock::now() - start).count());
  if (arrivals_s.empty()) return NothingCame(err, "hz", topic, o.window_s, **probe);
  std::vector<double> periods_ms;
  for (size_t i = 1; i < arrivals_s.size(); ++i)
    periods_ms.push_back(1000 * (arrivals_s[i] - arrivals_s[i - 1]));
  json r = {{"topic", topic}, {"window_s", o.window_s}, {"samples", arrivals_s.size()}};
  if (!periods_ms.empty()) {
    double sum = 0, sq = 0;
    for (double p : periods_ms) sum += p, sq += p * p;
    const double n = static_cast<double>(periods_ms.size()), mean = sum / n;
    r["rate_hz"] = 1000 / mean;
    r["period_mean_ms"] = mean;
    r["period_min_ms"] = *std::min_element(periods_ms.begin(), periods_ms.end());
    r["period_max_ms"] = *std::max_element(periods_ms.begin(), periods_ms.end());
    r["period_std_ms"] = std::sqrt(std::max(0.0, sq / n - mean * mean));
  }
  if (o.json) {
    out << r.dump() << "\n";
    return kExitOk;
  }
  out << topic << ": " << r["samples"].get<size_t>() << " samples in " << FormatNumber(o.window_s)
      << " s";
  if (r.contains("rate_hz"))
    out << ", " << FormatNumber(r["rate_hz"].get<double>()) << " Hz (period mean "
        << FormatNumber(r["period_mean_ms"].get<double>()) << " ms, min "
        << FormatNumber(r["period_min_ms"].get<double>()) << ", max "
        << FormatNumber(r["period_max_ms"].get<double>()) << ", std "
        << FormatNumber(r["period_std_ms"].get<double>()) << ")";
  out << "\n";
  return kExitOk;
}

}  // namespace wla3::cli
