// g1sim_bad_policy: a policy that answers every observation on rt/wla3/observations with
// broken (or, within every limit, dangerous) action chunks, to check that `wla3-g1sim run` rejects
// and counts them and never crashes.
//
//   g1sim_bad_policy --domain D --mode flood   every kind of malformed chunk per observation,
//                                              and one whose bytes no serializer would
//                                              write (a boolean of 2), from a second
//                                              participant that publishes raw CDR
//   g1sim_bad_policy --domain D --mode late    well-formed chunks, sent after --delay-ms
//   g1sim_bad_policy --domain D --mode alternate  a robot's 1st, 3rd, ... observation gets
//                                                 a non-finite chunk, the others a hold
//
// Runs until SIGTERM/SIGINT; prints "bad-policy ready" once its endpoints exist and
// "bad-policy sent N" when it stops.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstring>
#include <deque>
#include <iostream>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>

#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>

#include "wla3/dds/endpoint.h"
#include "wla3/dds/participant.h"
#include "wla3_idl/robotPubSubTypes.h"

namespace msg = wla3_msgs::msg;

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

struct Obs {
  std::string robot_id;
  uint64_t episode_id = 0, seq = 0;
  uint32_t step = 0;
  msg::Time stamp;
  std::vector<float> state;
  std::chrono::steady_clock::time_point received;
};

// A chunk that holds the observed state for 30 steps: well formed for a 16-D G1.
msg::ActionChunk Hold(const Obs& o, uint64_t seq) {
  msg::ActionChunk c;
  c.version(1);
  c.robot_id(o.robot_id);
  c.episode_id(o.episode_id);
  c.seq(seq);
  c.obs_seq(o.seq);
  c.obs_stamp(o.stamp);
  c.obs_step(o.step);
  c.horizon(30);
  c.action_dim(16);
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 16; ++j) {
      c.actions()[i][j] = j < static_cast<int>(o.state.size()) ? o.state[j] : 0.f;
      c.valid()[i][j] = true;
    }
  return c;
}

// Publishes bytes as they are under another type's name: how a hostile or broken
// participant puts a payload on the wire that no generated serializer would write.
class RawBytesType : public eprosima::fastdds::dds::TopicDataType {
 public:
  using Payload = eprosima::fastrtps::rtps::SerializedPayload_t;
  RawBytesType(const std::string& name, uint32_t max_size) {
    setName(name.c_str());
    m_typeSize = max_size;
    m_isGetKeyDefined = false;
  }
  bool serialize(void* data, Payload* payload) override {
    const auto* b = static_cast<const std::vector<uint8_t>*>(data);
    if (b->size() > payload->max_size) return false;
    std::memcpy(payload->data, b->data(), b->size());
    payload->length = static_cast<uint32_t>(b->size());
    payload->encapsulation = CDR_LE;
    return true;
  }
  bool deserialize(Payload*, void*) override { return false; }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    const uint32_t n = static_cast<uint32_t>(static_cast<std::vector<uint8_t>*>(data)->size());
    return [n] { return n; };
  }
  void* createData() override { return new std::vector<uint8_t>(); }
  void deleteData(void* data) override { delete static_cast<std::vector<uint8_t>*>(data); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) override { return false; }
};

// The chunk's CDR bytes with its last boolean (latents_valid, set to true) made 2: a
// fastcdr BadParamException for a reader that does not refuse it.
std::vector<uint8_t> BadBoolean(msg::ActionChunk c) {
  c.latents_valid(true);
  msg::ActionChunkPubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t out(type.getSerializedSizeProvider(&c)());
  if (!type.serialize(&c, &out)) return {};
  std::vector<uint8_t> b(out.data, out.data + out.length);
  for (size_t i = b.size(); i-- > 0;)
    if (b[i] == 1) {
      b[i] = 2;
      break;
    }
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"g1sim_bad_policy: answers observations with broken action chunks"};
  int domain = 0;
  std::string mode = "flood";
  int delay_ms = 1000;
  app.add_option("--domain", domain)->required();
  app.add_option("--mode", mode)->check(CLI::IsMember({"flood", "late", "alternate"}));
  app.add_option("--delay-ms", delay_ms, "late mode: answer this long after the observation");
  CLI11_PARSE(app, argc, argv);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  wla3::dds::ParticipantOptions po = wla3::dds::ParticipantOptionsFromEnv();
  po.domain = domain;
  po.name = "g1sim-bad-policy";
  auto participant = wla3::dds::Participant::Create(po);
  if (!participant.ok()) {
    std::cerr << participant.status().ToString() << "\n";
    return 2;
  }
  std::mutex mu;
  std::condition_variable cv;
  std::deque<Obs> inbox;
  auto writer = wla3::dds::Writer<msg::ActionChunkPubSubType>::Create(
      **participant, "rt/wla3/action_chunks", {.reliable = true, .history_depth = 8});
  auto reader = wla3::dds::Reader<msg::ObservationPubSubType>::Create(
      **participant, "rt/wla3/observations", {.reliable = false, .history_depth = 8},
      [&](const msg::Observation& o, const wla3::dds::SampleMeta&) {
        Obs x{o.robot_id(),
              o.episode_id(),
              o.seq(),
              o.step(),
              o.stamp(),
              o.state(),
              std::chrono::steady_clock::now()};
        std::lock_guard<std::mutex> lock(mu);
        if (inbox.size() < 64) inbox.push_back(std::move(x));
        cv.notify_all();
      });
  if (!writer.ok() || !reader.ok()) {
    std::cerr << "cannot create endpoints\n";
    return 2;
  }
  // The raw writer needs a participant of its own: a topic has one type per participant.
  po.name = "g1sim-bad-policy-raw";
  auto raw_participant = wla3::dds::Participant::Create(po);
  if (!raw_participant.ok()) {
    std::cerr << raw_participant.status().ToString() << "\n";
    return 2;
  }
  msg::ActionChunkPubSubType chunk_type;
  auto raw_topic = (*raw_participant)
                       ->GetTopic("rt/wla3/action_chunks",
                                  new RawBytesType(chunk_type.getName(), chunk_type.m_typeSize));
  if (!raw_topic.ok()) {
    std::cerr << raw_topic.status().ToString() << "\n";
    return 2;
  }
  auto* raw_writer =
      (*raw_participant)
          ->publisher()
          ->create_datawriter(*raw_topic, wla3::dds::internal::MakeWriterQos(
                                              (*raw_participant)->publisher(),
                                              {.reliable = true, .history_depth = 8}));
  if (raw_writer == nullptr) {
    std::cerr << "cannot create the raw writer\n";
    return 2;
  }
  std::cout << "bad-policy ready" << std::endl;

  std::mt19937 rng(11);
  uint64_t seq = 1000000;
  int64_t sent = 0;
  std::map<std::string, std::deque<Obs>> history;  // per robot, its recent observations
  std::map<std::string, int64_t> answered;         // per robot (alternate mode)
  auto send = [&](const msg::ActionChunk& c) {
    if ((*writer)->Write(c).ok()) ++sent;
  };
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  while (!g_stop.load()) {
    Obs o;
    {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return !inbox.empty(); });
      if (inbox.empty()) continue;
      o = std::move(inbox.front());
      inbox.pop_front();
    }
    if (mode == "alternate") {
      msg::ActionChunk c = Hold(o, ++seq);
      if (answered[o.robot_id]++ % 2 == 0) c.actions()[4][1] = nan;
      send(c);
      continue;
    }
    if (mode == "late") {
      std::this_thread::sleep_until(o.received + std::chrono::milliseconds(delay_ms));
      send(Hold(o, ++seq));
      continue;
    }
    auto& h = history[o.robot_id];
    h.push_back(o);
    if (h.size() > 8) h.pop_front();
    msg::ActionChunk c = Hold(o, ++seq);
    c.actions()[3][5] = nan;  // non-finite
    send(c);
    c = Hold(o, ++seq);
    c.actions()[29][0] = -inf;
    send(c);
    c = Hold(o, ++seq);
    c.actions()[7][2] = 10.f;  // 10 rad: outside every joint's range
    send(c);
    c = Hold(o, ++seq);
    c.actions()[0][15] = 0.5f;  // gripper 0.5 m wide
    send(c);
    // Within every limit, but a swing of the arm the robot refuses itself: a shoulder
    // that moves 0.8 rad between two rows, and one 1.5 rad from where it is.
    const float toward_zero = o.state.empty() || o.state[0] >= 0 ? -1.f : 1.f;
    c = Hold(o, ++seq);
    for (int i = 10; i < 30; ++i) c.actions()[i][0] += 0.8f * toward_zero;
    send(c);
    c = Hold(o, ++seq);
    for (int i = 0; i < 30; ++i) c.actions()[i][0] += 1.5f * toward_zero;
    send(c);
    c = Hold(o, ++seq);
    c.horizon(0);
    send(c);
    c = Hold(o, ++seq);
    c.horizon(31);
    send(c);
    c = Hold(o, ++seq);
    c.horizon(65535);
    send(c);
    c = Hold(o, ++seq);
    c.action_dim(7);
    send(c);
    c = Hold(o, ++seq);
    c.action_dim(33);
    send(c);
    c = Hold(o, ++seq);
    c.valid()[10][20] = true;  // marks a coordinate the G1 does not have
    send(c);
    c = Hold(o, ++seq);
    c.version(7);
    send(c);
    // Garbage: random bits everywhere in the arrays, random shape fields.
    c = Hold(o, ++seq);
    for (auto& row : c.actions())
      for (auto& x : row) {
        uint32_t bits = rng();
        std::memcpy(&x, &bits, sizeof x);
      }
    for (auto& row : c.valid())
      for (auto& b : row) b = rng() % 2;
    c.horizon(static_cast<uint16_t>(rng()));
    c.action_dim(static_cast<uint16_t>(rng()));
    send(c);
    // Another robot's chunk and an answer to another episode.
    c = Hold(o, ++seq);
    c.robot_id("not-" + o.robot_id);
    send(c);
    c = Hold(o, ++seq);
    c.episode_id(o.episode_id + 12345);
    send(c);
    // Bytes no serializer writes: a boolean of 2.
    std::vector<uint8_t> raw = BadBoolean(Hold(o, ++seq));
    if (!raw.empty() && raw_writer->write(&raw)) ++sent;
    // A well-formed answer to an observation three requests back: older than what the
    // robot already executes, as a rule. Not always: after refused answers the robot asks
    // again, so it may have executed nothing newer, and then this chunk passes its gate.
    // It also swings the shoulder 2 rad from where the robot was (within the joint's
    // range), so that it is refused either way, by the gate or by the jump bound, and an
    // episode is never pulled back to an old pose by chance.
    if (h.size() >= 4) {
      const Obs& old = h[h.size() - 4];
      c = Hold(old, ++seq);
      const float far_side = old.state.empty() || old.state[0] >= 0 ? -2.f : 2.f;
      for (int i = 0; i < 30; ++i) c.actions()[i][0] = far_side;
      send(c);
    }
  }
  std::cout << "bad-policy sent " << sent << std::endl;
  return 0;
}
