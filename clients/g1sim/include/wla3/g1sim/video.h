// Optional MP4 copies of an episode's camera streams (`wla3-g1sim record --mp4`).
//
// The HDF5 file stays the record of truth (lossless, with state and labels); the videos
// are for people to watch. One file per camera, "<stem>_<camera>.mp4", MPEG-4 Part 2
// ('mp4v', which Debian's OpenCV writes and reads back), at the episode's fps.
#pragma once

#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/data/episode.h"

namespace wla3::g1sim {

// Writes every camera of `episode` next to `stem`. Returns the paths written.
// Errors: InvalidArgument (an image stream that is not T×H×W×3), IoError (OpenCV could
// not open a file for writing).
Expected<std::vector<std::string>> WriteCameraVideos(const data::Episode& episode,
                                                     const std::string& stem);

}  // namespace wla3::g1sim
