// The part of a fixed camera's frame that a model reads, and the resize that reads it.
//
// The head camera of a G1 sees the robot's shoulders, the floor and the wall around the
// table. Resized whole to 32 px, an object 5 cm wide covers one or two pixels; cropped
// to the table first, it covers more of the model's pixels for the same compute
// (docs/gpm.md, "Head crop"). Training (core/stages reads episode files) and inference
// (gpm/inference.h) crop with the same FrameCrop, which the checkpoint carries.
#pragma once

#include <cstdint>
#include <string>

#include "wla3/common/status.h"

namespace wla3::models {

struct FrameCrop {
  // Fractions of the frame: left and right of its width, top and bottom of its height.
  // REQUIRES (Validate): 0 <= left < right <= 1 and 0 <= top < bottom <= 1.
  float left = 0.0f, top = 0.0f, right = 1.0f, bottom = 1.0f;

  bool IsWhole() const { return left == 0.0f && top == 0.0f && right == 1.0f && bottom == 1.0f; }
  Status Validate() const;
  // "left,top,right,bottom" (e.g. "0.15,0.2,0.85,0.75"); "" is the whole frame.
  // InvalidArgument names what is wrong with the text.
  static Expected<FrameCrop> Parse(const std::string& text);
  // The form Parse reads; "" for the whole frame. Parse(ToString()) == *this.
  std::string ToString() const;
  bool operator==(const FrameCrop&) const = default;
};

// Crops `crop` of an RGB frame (height x width x 3, row-major) and resizes it to
// size x size x 3 into dst: each output pixel is the rounded mean of the source pixels
// its cell covers (area average when shrinking, nearest when growing). The crop's pixel
// box is [floor(left * width), ceil(right * width)) x [floor(top * height),
// ceil(bottom * height)), at least one pixel each way. REQUIRES: crop.Validate() ok,
// height, width, size >= 1.
void CropResizeRgb(const uint8_t* src, int height, int width, const FrameCrop& crop, int size,
                   uint8_t* dst);

}  // namespace wla3::models
