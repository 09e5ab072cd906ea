#include "wla3/policy/zero_policy.h"

#include <algorithm>

#include "wla3/policy/embodiment.h"

namespace wla3::policy {
namespace {

class ZeroComputePolicy final : public Policy {
 public:
  ZeroComputePolicy(PolicyMetadata m, const Embodiment& e) : meta_(std::move(m)), e_(e) {}
  const PolicyMetadata& metadata() const override { return meta_; }

  Status Infer(const Observation& obs, uint64_t, const RtcGuide*, ChunkOut* out,
               bool* guided) override {
    out->horizon = meta_.horizon;
    out->action_dim = meta_.action_dim;
    for (int j = 0; j < meta_.action_dim; ++j) {
      const float v = std::clamp(obs.state[j], e_.low[j], e_.high[j]);
      for (int i = 0; i < meta_.horizon; ++i) out->actions[i][j] = v;
    }
    out->SetMask();
    out->latents_valid = false;
    if (guided != nullptr) *guided = false;
    return Status::Ok();
  }

 private:
  PolicyMetadata meta_;
  const Embodiment& e_;
};

}  // namespace

Status ZeroComputeOptions::Validate() const {
  if (horizon < 1 || horizon > kHorizonMax)
    return Status::InvalidArgument("ZeroComputeOptions: horizon must be within 1..30");
  if (!(fps > 0)) return Status::InvalidArgument("ZeroComputeOptions: fps must be > 0");
  return Status::Ok();
}

Expected<std::unique_ptr<Policy>> MakeZeroComputePolicy(const ZeroComputeOptions& o) {
  WLA3_RETURN_IF_ERROR(o.Validate());
  const Embodiment* e = FindEmbodiment(o.embodiment);
  if (e == nullptr)
    return Status::InvalidArgument("unknown embodiment '" + o.embodiment +
                                   "' (known: " + KnownEmbodiments() + ")");
  PolicyMetadata m;
  m.kind = "zero-compute";
  m.embodiment = e->name;
  m.state_dim = e->state_dim;
  m.action_dim = e->action_dim;
  m.horizon = o.horizon;
  m.fps = o.fps;
  m.flow_steps = 0;
  m.cameras = e->cameras;
  // It reads no pixels; it advertises the G1 simulator's camera size.
  m.image_height = m.image_width = 64;
  return std::unique_ptr<Policy>(new ZeroComputePolicy(std::move(m), *e));
}

}  // namespace wla3::policy
