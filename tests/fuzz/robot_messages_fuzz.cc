// Fuzz target: the receive paths of the robot messages, fed samples decoded from raw CDR
// bytes as a reader decodes them (dds::CheckedType):
//  - an ActionChunk at the robot: the checks of wla3-g1sim run (g1sim::CheckChunk with
//    the simulated G1's limits and the robot's jump bounds, CheckJumpFrom from a state),
//    then the action queue (Push, and Pop of the steps it covers);
//  - an Observation at the policy service: policy::FromSample, then PolicyEngine::Submit
//    and ProcessOne over the zero-compute policy (its input checks, chunking and output
//    checks), whose chunks go to a sink that keeps nothing.
// An input is records [kind: 1 byte][length: 2 bytes, little-endian][CDR payload]. Each
// sample must be used or refused; a crash, an uncaught exception or a sanitizer report
// is a bug. The engine and the queue keep their state from one input to the next, as a
// running robot and service do.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "cdr_records.h"
#include "fuzz_files.h"
#include "wla3/catalogue/embodiment.h"
#include "wla3/g1sim/action_queue.h"
#include "wla3/policy/engine.h"
#include "wla3/policy/observation_sample.h"
#include "wla3/policy/zero_policy.h"
#include "wla3_idl/robotPubSubTypes.h"

namespace {

namespace msg = ::wla3_msgs::msg;
namespace g1 = ::wla3::g1sim;
namespace pol = ::wla3::policy;

enum Kind : uint8_t { kChunk, kObservation, kKinds };
constexpr int kDim = 16;  // the simulated G1's native action: 14 joints, 2 grippers

g1::ChunkLimits G1Limits() {
  g1::ChunkLimits l;
  l.dim = kDim;
  for (int arm = 0; arm < 2; ++arm)
    for (const auto& j : wla3::catalogue::kG1ArmJointRange) {
      l.low.push_back(j.low);
      l.high.push_back(j.high);
    }
  for (int gripper = 0; gripper < 2; ++gripper) {
    l.low.push_back(0);
    l.high.push_back(wla3::catalogue::kG1GripperMaxWidth);
  }
  l.joint_dims = 2 * wla3::catalogue::kG1ArmJoints;
  l.max_step_jump = 0.5;  // wla3-g1sim run's --max-step-jump and --max-jump defaults
  l.max_jump = 1.0;
  return l;
}

class DiscardingSink final : public pol::EngineSink {
 public:
  wla3::Status PublishChunk(const pol::ChunkHeader&, const pol::ChunkOut&) override {
    return wla3::Status::Ok();
  }
  void PublishTiming(const pol::ChunkTimingRecord&) override {}
};

struct Robot {
  Robot() : limits(G1Limits()), queue(kDim, std::move(g1::MakeBlendRule("average")).value()) {}
  void OnChunk(const msg::ActionChunk& c) {
    g1::ChunkView v;
    v.version = c.version();
    v.seq = c.seq();
    v.obs_seq = c.obs_seq();
    v.obs_step = c.obs_step();
    v.horizon = c.horizon();
    v.action_dim = c.action_dim();
    v.actions = &c.actions();
    v.valid = &c.valid();
    g1::ChunkCheck check = g1::CheckChunk(v, limits);
    if (!check.chunk) return;
    const double state[kDim] = {};
    const int64_t step = c.obs_step();
    if (g1::CheckJumpFrom(*check.chunk, step, state, limits)) return;
    queue.Push(*check.chunk, step);
    for (int64_t s = step; s < step + check.chunk->horizon; ++s) (void)queue.Pop(s);
  }
  g1::ChunkLimits limits;
  g1::ActionQueue queue;
};

struct Service {
  Service() {
    auto p = pol::MakeZeroComputePolicy({});
    if (!p.ok()) __builtin_trap();
    policy = std::move(p).value();
    pol::EngineOptions o;
    o.max_robots = 4;
    engine = std::make_unique<pol::PolicyEngine>(*policy, o, &sink);
  }
  void OnObservation(const msg::Observation& s, int64_t received_ns) {
    engine->Submit(pol::FromSample(s), received_ns);
    while (engine->ProcessOne(wla3::Deadline::InMillis(0))) {
    }
  }
  std::unique_ptr<pol::Policy> policy;
  DiscardingSink sink;
  std::unique_ptr<pol::PolicyEngine> engine;
};

// --- seeds: a valid chunk and a valid observation ---

void WriteSeeds(const std::string& dir) {
  const g1::ChunkLimits l = G1Limits();
  msg::ActionChunk c;
  c.version(1);
  c.robot_id("robot-1");
  c.seq(1);
  c.obs_seq(1);
  c.obs_step(0);
  c.horizon(30);
  c.action_dim(kDim);
  for (int r = 0; r < 30; ++r)
    for (int d = 0; d < kDim; ++d) {
      c.actions()[r][d] = float(std::clamp(0.0, l.low[d], l.high[d]));
      c.valid()[r][d] = true;
    }
  msg::Observation o;
  o.version(1);
  o.robot_id("robot-1");
  o.episode_id(1);
  o.seq(1);
  o.embodiment("agibot_g1");
  o.instruction("pick up the cube");
  o.state(std::vector<float>(kDim, 0.0f));
  msg::Image im;
  im.camera("head");
  im.height(32);
  im.width(32);
  im.encoding("rgb8");
  im.data(std::vector<uint8_t>(32 * 32 * 3, 128));
  o.images().push_back(im);
  std::vector<uint8_t> bytes;
  wla3::fuzz::AppendRecord<msg::ActionChunkPubSubType>(&bytes, kChunk, c);
  wla3::fuzz::AppendRecord<msg::ObservationPubSubType>(&bytes, kObservation, o);
  wla3::fuzz::WriteSeed(dir, "chunk-and-observation", bytes);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* dir = wla3::fuzz::SeedDir()) WriteSeeds(dir);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static Robot robot;
  static Service service;
  static int64_t clock_ns = 0;
  wla3::fuzz::ForEachRecord(data, size, [](uint8_t kind, const uint8_t* sample, size_t len) {
    if (kind % kKinds == kChunk) {
      msg::ActionChunk c;
      if (wla3::fuzz::DecodeCdr<msg::ActionChunkPubSubType>(sample, len, &c)) robot.OnChunk(c);
    } else {
      msg::Observation o;
      if (wla3::fuzz::DecodeCdr<msg::ObservationPubSubType>(sample, len, &o))
        service.OnObservation(o, clock_ns += 1000000);
    }
  });
  return 0;
}
