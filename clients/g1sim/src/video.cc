#include "wla3/g1sim/video.h"

#include <cstdio>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace wla3::g1sim {

Expected<std::vector<std::string>> WriteCameraVideos(const data::Episode& episode,
                                                     const std::string& stem) {
  std::vector<std::string> written;
  for (const auto& [camera, images] : episode.images) {
    if (images.dims.size() != 4 || images.dims[3] != 3)
      return Status::InvalidArgument("camera '" + camera + "' is not a T×H×W×3 image stream");
    const int frames = static_cast<int>(images.dims[0]);
    const int h = static_cast<int>(images.dims[1]);
    const int w = static_cast<int>(images.dims[2]);
    const std::string path = stem + "_" + camera + ".mp4";
    cv::VideoWriter writer(path, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), episode.attrs.fps,
                           cv::Size(w, h));
    if (!writer.isOpened()) return Status::IoError("OpenCV cannot open " + path + " for writing");
    cv::Mat bgr;
    const size_t frame_bytes = static_cast<size_t>(h) * w * 3;
    for (int t = 0; t < frames; ++t) {
      // OpenCV wants BGR; the episode holds RGB.
      const cv::Mat rgb(
          h, w, CV_8UC3,
          const_cast<uint8_t*>(images.data.data() + static_cast<size_t>(t) * frame_bytes));
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      writer.write(bgr);
    }
    writer.release();
    written.push_back(path);
  }
  return written;
}

}  // namespace wla3::g1sim
