#include "wla3/models/wlam/dropout.h"

#include "wla3/common/check.h"

namespace wla3::models::wlam {

int StreamMask::kept() const {
  int k = state ? 1 : 0;
  for (bool c : camera) k += c ? 1 : 0;
  return k;
}

StreamMask SampleStreamMask(const StreamMask& recorded, float p, tensor::Rng& rng) {
  WLA3_CHECK(recorded.kept() >= 1) << "a transition without any recorded stream";
  WLA3_CHECK(p >= 0.0f && p <= 1.0f) << "dropout probability " << p;
  StreamMask out;
  // One uniform per stream slot in a fixed order, drawn whether or not the stream is
  // recorded, so that the draws of a sample do not depend on its family.
  for (int s = 0; s < kNumCameraSlots; ++s) {
    const bool drop = rng.Uniform() < p;
    out.camera[s] = recorded.camera[s] && !drop;
  }
  const bool drop_state = rng.Uniform() < p;
  out.state = recorded.state && !drop_state;
  const uint64_t pick = rng.NextU64();
  if (out.kept() == 0) {
    int index = static_cast<int>(pick % static_cast<uint64_t>(recorded.kept()));
    for (int s = 0; s < kNumCameraSlots; ++s) {
      if (recorded.camera[s] && index-- == 0) out.camera[s] = true;
    }
    if (recorded.state && index == 0) out.state = true;
  }
  return out;
}

void ApplyStreamMask(const StreamMask& mask, int64_t i, TransitionBatch* batch) {
  WLA3_CHECK(i >= 0 && i < batch->n) << "transition " << i;
  for (int s = 0; s < kNumCameraSlots; ++s)
    batch->camera_input[s][i] = mask.camera[s] && batch->camera_recorded[s][i] > 0 ? 1.0f : 0.0f;
  batch->state_input[i] = mask.state && batch->state_recorded[i] > 0 ? 1.0f : 0.0f;
}

}  // namespace wla3::models::wlam
