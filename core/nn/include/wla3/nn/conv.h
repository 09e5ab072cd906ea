// Convolutions over channels-last images and the spatial-softmax keypoint encoder
// (Levine et al. 2016, "End-to-End Training of Deep Visuomotor Policies"): a small
// convolutional stack whose last layer scores every position once per keypoint; the
// softmax over positions turns each score map into the expected image coordinate of
// what it detects. The coordinates are continuous, so an object a few pixels wide is
// located to sub-pixel precision, which patch tokens of a low-resolution frame do not give.
//
//   KeypointEncoder enc(arena, "stem", {.height = 32, .width = 32, .keypoints = 16});
//   Tensor kp = enc.Forward(images);   // [B, 3, 32, 32] in [0, 1] -> [B, 16, 2]
#pragma once

#include <string>
#include <vector>

#include "wla3/nn/layers.h"

namespace wla3::nn {

struct Conv2dOptions {
  int64_t in = 0, out = 0;  // channels. REQUIRES: >= 1
  int kernel = 3;
  int stride = 1;
  int pad = 1;  // zero padding on every side. REQUIRES: pad < kernel
};

// x [B, H, W, in] -> [B, Ho, Wo, out] (tensor::Im2Col gives Ho, Wo). Parameters
// "<prefix>.weight" [out, kernel*kernel*in] ordered (dy, dx, c) and "<prefix>.bias"
// [out], initialised as torch.nn.Conv2d (uniform in +-1/sqrt(fan_in)).
class Conv2d {
 public:
  Conv2d() = default;
  Conv2d(ParameterArena& arena, const std::string& prefix, const Conv2dOptions& options);
  Tensor Forward(const Tensor& x) const;

 private:
  Linear proj_;
  Conv2dOptions options_;
};

// features [B, H, W, K] -> [B, K, 2]: per channel k, softmax over the H*W positions and
// the expectation of (x, y) under it, with pixel centres spanning [-1, 1] left to right
// and top to bottom. REQUIRES: H, W >= 1.
Tensor SpatialSoftmax(const Tensor& features);

struct KeypointEncoderOptions {
  int64_t channels = 3;
  int64_t height = 0, width = 0;  // REQUIRES: >= 4
  // Widths of the 3x3 convolutions; the first runs at stride `first_stride`, the second at
  // stride 2, the rest at the resolution the second leaves.
  std::vector<int64_t> widths = {16, 32};
  int64_t keypoints = 16;  // REQUIRES: >= 1
  // 2: the first convolution reads every pixel of a high-resolution frame but computes at
  // half its resolution, so a 64 px frame costs what a 32 px one does at stride 1.
  // REQUIRES: 1 or 2, and height, width >= 4 * first_stride.
  int first_stride = 1;
};

// images [B, C, H, W] -> keypoints [B, K, 2] in [-1, 1]: ReLU 3x3 convolutions, a 1x1
// convolution to K score maps, SpatialSoftmax. Parameters "<prefix>.conv.<i>.*" and
// "<prefix>.score.*".
class KeypointEncoder {
 public:
  KeypointEncoder() = default;
  KeypointEncoder(ParameterArena& arena, const std::string& prefix,
                  const KeypointEncoderOptions& options);
  Tensor Forward(const Tensor& images) const;
  int64_t keypoints() const { return options_.keypoints; }

 private:
  std::vector<Conv2d> convs_;
  Conv2d score_;
  KeypointEncoderOptions options_;
};

}  // namespace wla3::nn
