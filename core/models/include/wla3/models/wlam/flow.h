// Optical-flow targets for WLAM's flow term: OpenCV's DIS optical flow (Kroeger et al.
// 2016; cv::DISOpticalFlow) between two RGB frames of one camera. The paper uses RAFT
// features; DIS is the classical dense flow OpenCV ships (DESIGN.md §1).
#pragma once

#include <cstdint>
#include <vector>

namespace wla3::models::wlam {

// Dense flow from `frame0` to `frame1` (both height x width x 3 uint8 RGB, row-major):
// returns height x width x 2 floats (dx, dy) in pixels, such that frame1(y + dy, x + dx)
// ~ frame0(y, x). Deterministic (single-threaded DIS, fixed preset).
// REQUIRES: both frames have width * height * 3 bytes; width, height >= 8.
std::vector<float> DisFlow(const uint8_t* frame0, const uint8_t* frame1, int width, int height);

}  // namespace wla3::models::wlam
