// Cross-modal transition dropout (paper §3.1 and Appendix A).
//
// The mask is drawn over the streams an example has recorded (and the variant uses):
// its camera streams and, when recorded, its embodiment-state stream. Each stream is
// dropped independently with probability p; if that would drop every stream, one
// recorded stream, chosen uniformly, is kept, so at least one stream always remains.
// One mask describes the transition: the caller applies it to both endpoints t and t+h
// (TransitionBatch holds one camera_input / state_input per transition), so masking
// never looks like a physical change. The decoder is not masked, and streams that are
// not recorded are never kept. Annotation uses no dropout (InputAllRecorded).
#pragma once

#include <array>
#include <cstdint>

#include "wla3/models/wlam/wlam.h"
#include "wla3/tensor/rng.h"

namespace wla3::models::wlam {

struct StreamMask {
  std::array<bool, kNumCameraSlots> camera{};  // the encoder sees camera slot s
  bool state = false;                          // the encoder sees the state
  int kept() const;
};

// `recorded` names the available streams. p in [0, 1]; p == 0 keeps every recorded
// stream. REQUIRES: at least one stream recorded.
StreamMask SampleStreamMask(const StreamMask& recorded, float p, tensor::Rng& rng);

// Writes `mask` into transition i of the batch (camera_input, state_input).
void ApplyStreamMask(const StreamMask& mask, int64_t i, TransitionBatch* batch);

}  // namespace wla3::models::wlam
