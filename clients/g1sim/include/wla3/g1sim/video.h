// Browser-playable videos for people to watch: H.264 in MP4 ('avc1' through OpenCV's
// FFmpeg backend and Debian's libx264), which Chromium and Firefox play; OpenCV's
// default MPEG-4 Part 2 ('mp4v') they refuse. The HDF5 episode stays the record of truth
// (lossless, with state and labels).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/data/episode.h"

namespace wla3::g1sim {

// One H.264 MP4 file written frame by frame from RGB images of a fixed size. Until Close
// it is written under a hidden name beside `path` (".<file name>"), then renamed, so that
// the file at `path` is always whole.
class H264Writer {
 public:
  // Errors: InvalidArgument (a size that is not even and within 2..4096, or fps <= 0),
  // IoError (OpenCV could not open `path` with an H.264 encoder).
  static Expected<std::unique_ptr<H264Writer>> Open(const std::string& path, double fps, int width,
                                                    int height);
  ~H264Writer();
  // `rgb`: height*width*3 bytes, row-major, top row first.
  void WriteRgb(const uint8_t* rgb);
  // Finishes the file; later writes are ignored. Returns the frames written.
  int Close();
  const std::string& path() const { return path_; }

 private:
  struct Impl;
  H264Writer(std::string path, std::unique_ptr<Impl> impl);
  std::string path_;
  std::unique_ptr<Impl> impl_;
  int frames_ = 0;
};

// Writes every camera of `episode` next to `stem`: one file per camera,
// "<stem>_<camera>.mp4", at the episode's fps (`wla3-g1sim record --mp4`). Returns the
// paths written. Errors: InvalidArgument (an image stream that is not T×H×W×3 with even
// H and W), IoError (a file that could not be opened for writing).
Expected<std::vector<std::string>> WriteCameraVideos(const data::Episode& episode,
                                                     const std::string& stem);

}  // namespace wla3::g1sim
