// Synthetic observations and policies for the policy-service unit tests.
#pragma once

#include <functional>
#include <string>

#include "wla3/policy/embodiment.h"
#include "wla3/policy/policy.h"

namespace wla3::policy::test {

// A G1 observation that passes CheckObservation: three 64x64 rgb8 cameras (and depth,
// which the service ignores), a mid-range state.
inline Observation GoodObservation(const std::string& robot, uint64_t seq, uint32_t step = 0,
                                   uint64_t episode = 1) {
  Observation o;
  o.robot_id = robot;
  o.episode_id = episode;
  o.seq = seq;
  o.step = step;
  o.stamp_ns = 1;
  o.embodiment = "agibot_g1";
  o.instruction = "put the eraser on the shelf";
  for (const char* cam : {"head", "hand_left", "hand_right"}) {
    CameraImage im;
    im.camera = cam;
    im.height = im.width = 64;
    im.encoding = "rgb8";
    im.data.assign(64 * 64 * 3, 100);
    o.images.push_back(im);
    im.encoding = "16UC1";
    im.data.assign(64 * 64 * 2, 0);
    o.images.push_back(im);
  }
  const Embodiment* e = FindEmbodiment("agibot_g1");
  for (int j = 0; j < 16; ++j) o.state.push_back(0.5f * (e->low[j] + e->high[j]));
  return o;
}

// A policy whose chunks are made by a function; counts calls and remembers seeds.
class FnPolicy final : public Policy {
 public:
  using Fn = std::function<void(const Observation&, const RtcGuide*, ChunkOut*)>;
  explicit FnPolicy(Fn fn) : fn_(std::move(fn)) {
    meta_.kind = "test";
    meta_.flow_steps = 10;
  }
  const PolicyMetadata& metadata() const override { return meta_; }
  Status Infer(const Observation& obs, uint64_t seed, const RtcGuide* guide, ChunkOut* out,
               bool* guided) override {
    ++calls;
    last_seed = seed;
    last_guide_present = guide != nullptr;
    out->horizon = 30;
    out->action_dim = 16;
    for (int i = 0; i < 30; ++i)
      for (int j = 0; j < 16; ++j) out->actions[i][j] = obs.state[j];
    out->SetMask();
    if (fn_) fn_(obs, guide, out);
    if (guided) *guided = false;
    return Status::Ok();
  }
  int calls = 0;
  uint64_t last_seed = 0;
  bool last_guide_present = false;

 private:
  Fn fn_;
  PolicyMetadata meta_;
};

}  // namespace wla3::policy::test
