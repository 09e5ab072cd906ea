// A second DDS vendor on the robot topics, as a ROS 2 node sees them: Cyclone DDS
// (Debian's cyclonedds-dev), with types that its idlc generated from the IDL of the ROS 2
// package wla3_msgs (idl/ros2/msgs.py idl: the .msg files under ROS 2's DDS names, 2-D
// arrays flattened), plays a robot against wla3-policy (Fast DDS, types from idl/ros2) in
// another process. Its observation gets a chunk back, and it reads the service's status.
// A drift in a type's name, layout or a topic's name breaks the match or the decoding
// and fails the test. Cyclone talks to the service over UDP on loopback, with unicast
// discovery (the service's local profile whitelists 127.0.0.1; loopback has no
// multicast) to every participant index the wla3 programs draw from (DrawParticipantId,
// about 120 per domain).
#include <dds/dds.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "wla3_msgs.h"  // idlc's C types (wla3_msgs::msg::dds_::*, builtin_interfaces)
#include "wla3/idl/robot_topics.h"
#include "wla3/testing/support.h"

namespace wla3 {
namespace {

using testing::BinPath;
using testing::Command;
using testing::TempDir;

constexpr char kCycloneConfig[] =
    "<CycloneDDS><Domain Id=\"any\"><General><Interfaces>"
    "<NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>120</MaxAutoParticipantIndex>"
    "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>";

// A Cyclone entity, deleted with everything it owns when the test ends.
struct Entity {
  dds_entity_t id;
  explicit Entity(dds_entity_t e) : id(e) {}
  ~Entity() {
    if (id > 0) dds_delete(id);
  }
};

// Takes one sample of `reader` (type T) and, when it holds data, hands it to `check`.
// True when a sample with data was taken.
template <typename T, typename F>
bool TakeOne(dds_entity_t reader, F check) {
  void* loaned[1] = {nullptr};
  dds_sample_info_t info[1];
  const dds_return_t n = dds_take(reader, loaned, info, 1, 1);
  if (n <= 0) return false;
  const bool valid = info[0].valid_data;
  if (valid) check(*static_cast<const T*>(loaned[0]));
  dds_return_loan(reader, loaned, n);
  return valid;
}

TEST(CycloneInterop, ACycloneRobotGetsChunksFromWla3PolicyAndReadsItsStatus) {
  TempDir dir("cyclone-interop");
  const int domain = testing::UniqueDomain();
  auto p = Command(BinPath("wla3-policy"), {"--policy", "zero", "--domain", std::to_string(domain),
                                            "--status-period-ms", "200"});
  p.output_path = dir.File("policy.log");
  auto policy = testing::SpawnReady(p, "wla3-policy ready", Deadline::InMillis(20000));
  ASSERT_TRUE(policy.ok()) << policy.status().ToString();

  ::setenv("CYCLONEDDS_URI", kCycloneConfig, 1);
  Entity participant(dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr));
  ASSERT_GT(participant.id, 0) << dds_strretcode(participant.id);
  const dds_entity_t obs_topic =
      dds_create_topic(participant.id, &wla3_msgs_msg_dds__Observation__desc,
                       idl::kObservationTopic, nullptr, nullptr);
  const dds_entity_t chunk_topic =
      dds_create_topic(participant.id, &wla3_msgs_msg_dds__ActionChunk__desc,
                       idl::kActionChunkTopic, nullptr, nullptr);
  const dds_entity_t status_topic =
      dds_create_topic(participant.id, &wla3_msgs_msg_dds__PolicyStatus__desc,
                       idl::kPolicyStatusTopic, nullptr, nullptr);
  ASSERT_GT(obs_topic, 0) << dds_strretcode(obs_topic);
  ASSERT_GT(chunk_topic, 0) << dds_strretcode(chunk_topic);
  ASSERT_GT(status_topic, 0) << dds_strretcode(status_topic);

  // The robot's QoS (docs/topics.md): observations best-effort, chunks reliable, status
  // reliable and transient-local (a late reader gets the last one).
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
  const dds_entity_t obs_writer = dds_create_writer(participant.id, obs_topic, qos, nullptr);
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 8);
  const dds_entity_t chunk_reader = dds_create_reader(participant.id, chunk_topic, qos, nullptr);
  dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
  const dds_entity_t status_reader = dds_create_reader(participant.id, status_topic, qos, nullptr);
  dds_delete_qos(qos);
  ASSERT_GT(obs_writer, 0) << dds_strretcode(obs_writer);
  ASSERT_GT(chunk_reader, 0) << dds_strretcode(chunk_reader);
  ASSERT_GT(status_reader, 0) << dds_strretcode(status_reader);

  // Discovery across vendors: every endpoint matches the service's.
  auto matched_pub = [&](dds_entity_t w) {
    dds_publication_matched_status_t s{};
    return dds_get_publication_matched_status(w, &s) == DDS_RETCODE_OK && s.current_count >= 1;
  };
  auto matched_sub = [&](dds_entity_t r) {
    dds_subscription_matched_status_t s{};
    return dds_get_subscription_matched_status(r, &s) == DDS_RETCODE_OK && s.current_count >= 1;
  };
  ASSERT_TRUE(testing::WaitFor([&] { return matched_pub(obs_writer); }, 20000))
      << "the service's observation reader never matched Cyclone's writer\n"
      << (*policy)->Output();
  ASSERT_TRUE(testing::WaitFor([&] { return matched_sub(chunk_reader); }, 20000))
      << "Cyclone's chunk reader never matched the service's writer";
  ASSERT_TRUE(testing::WaitFor([&] { return matched_sub(status_reader); }, 20000))
      << "Cyclone's status reader never matched the service's writer";

  // The status, as the service publishes it: what a robot must send.
  std::vector<float> low, high;  // the action limits the status announces
  ASSERT_TRUE(testing::WaitFor(
      [&] {
        return TakeOne<wla3_msgs_msg_dds__PolicyStatus_>(status_reader, [&](const auto& st) {
          EXPECT_STREQ(st.embodiment, "agibot_g1");
          EXPECT_EQ(st.state_dim, 16u);
          EXPECT_EQ(st.action_dim, 16u);
          EXPECT_EQ(st.horizon, 30u);
          EXPECT_EQ(st.cameras._length, 3u);
          if (st.cameras._length > 0) {
            EXPECT_STREQ(st.cameras._buffer[0], "head");
          }
          low.assign(st.action_low._buffer, st.action_low._buffer + st.action_low._length);
          high.assign(st.action_high._buffer, st.action_high._buffer + st.action_high._length);
        });
      },
      20000, 50));

  ASSERT_EQ(low.size(), 16u);
  ASSERT_EQ(high.size(), 16u);

  // One G1 observation: the three rgb8 cameras at 16 x 16, a 16-D state.
  std::vector<uint8_t> pixels(16 * 16 * 3, 128);
  char camera_names[3][16] = {"head", "hand_left", "hand_right"};
  char rgb8[] = "rgb8";
  wla3_msgs_msg_dds__Image_ images[3];
  for (int c = 0; c < 3; ++c) {
    images[c].camera = camera_names[c];
    images[c].height = images[c].width = 16;
    images[c].encoding = rgb8;
    images[c].data = {static_cast<uint32_t>(pixels.size()), static_cast<uint32_t>(pixels.size()),
                      pixels.data(), false};
  }
  float state[16];
  for (int j = 0; j < 16; ++j) state[j] = 0.01f * static_cast<float>(j);
  char robot_id[] = "cyclone-robot", embodiment[] = "agibot_g1",
       instruction[] = "pick up the eraser", empty[] = "";
  wla3_msgs_msg_dds__Observation_ obs{};
  obs.version = 1;
  obs.robot_id = robot_id;
  obs.episode_id = 7;
  obs.embodiment = embodiment;
  obs.instruction = instruction;
  obs.images = {3, 3, images, false};
  obs.state = {16, 16, state, false};
  obs.extra_state = {0, 0, nullptr, false};
  obs.scene_id = empty;

  // Observations are best-effort: send one every 100 ms until a chunk answers.
  uint64_t seq = 0;
  ASSERT_TRUE(testing::WaitFor(
      [&] {
        obs.seq = ++seq;
        obs.step = static_cast<uint32_t>(seq);
        obs.stamp.sec = 1766620800;
        obs.stamp.nanosec = static_cast<uint32_t>(seq);
        EXPECT_EQ(dds_write(obs_writer, &obs), DDS_RETCODE_OK);
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        return TakeOne<wla3_msgs_msg_dds__ActionChunk_>(chunk_reader, [&](const auto& c) {
          EXPECT_STREQ(c.robot_id, "cyclone-robot");
          EXPECT_EQ(c.episode_id, 7u);
          EXPECT_GE(c.obs_seq, 1u);
          EXPECT_LE(c.obs_seq, seq);
          EXPECT_EQ(c.obs_step, static_cast<uint32_t>(c.obs_seq));
          EXPECT_EQ(c.obs_stamp.sec, 1766620800);
          EXPECT_EQ(c.obs_stamp.nanosec, static_cast<uint32_t>(c.obs_seq));
          EXPECT_EQ(c.horizon, 30);
          EXPECT_EQ(c.action_dim, 16);
          // The zero-compute policy holds the state, within the announced limits.
          // The .msg's flattened rows: ACTIONS_COLS (32) values per row, row-major.
          for (int i = 0; i < 30; ++i)
            for (int j = 0; j < 32; ++j) {
              EXPECT_EQ(c.valid[i * 32 + j], j < 16) << i << " " << j;
              if (j < 16) {
                EXPECT_FLOAT_EQ(c.actions[i * 32 + j], std::clamp(state[j], low[j], high[j]))
                    << i << " " << j;
              }
            }
        });
      },
      20000, 50))
      << "no chunk for Cyclone's observations\n"
      << (*policy)->Output();
}

}  // namespace
}  // namespace wla3
