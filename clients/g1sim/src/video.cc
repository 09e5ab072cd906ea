#include "wla3/g1sim/video.h"

#include <filesystem>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace wla3::g1sim {

struct H264Writer::Impl {
  cv::VideoWriter writer;
  std::string partial;  // written here, renamed to the path on Close
  cv::Mat bgr;
  int width = 0, height = 0;
};

H264Writer::H264Writer(std::string path, std::unique_ptr<Impl> impl)
    : path_(std::move(path)), impl_(std::move(impl)) {}
H264Writer::~H264Writer() { Close(); }

Expected<std::unique_ptr<H264Writer>> H264Writer::Open(const std::string& path, double fps,
                                                       int width, int height) {
  // 4:2:0 chroma halves both axes, so H.264 needs even sizes.
  if (width < 2 || height < 2 || width > 4096 || height > 4096 || width % 2 || height % 2)
    return Status::InvalidArgument("video " + path + ": the frame size " + std::to_string(width) +
                                   "x" + std::to_string(height) +
                                   " must be even and within 2..4096");
  if (!(fps > 0)) return Status::InvalidArgument("video " + path + ": fps must be > 0");
  auto impl = std::make_unique<Impl>();
  impl->width = width;
  impl->height = height;
  // A hidden name while it is written (FFmpeg picks the container from the ".mp4"), so a
  // reader listing the folder never sees half a file.
  const std::filesystem::path final_path(path);
  impl->partial = (final_path.parent_path() / ("." + final_path.filename().string())).string();
  impl->writer.open(impl->partial, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), fps,
                    cv::Size(width, height));
  if (!impl->writer.isOpened())
    return Status::IoError("video " + path +
                           ": OpenCV's FFmpeg backend cannot write H.264 there (a folder that "
                           "is missing or read-only, or FFmpeg without libx264)");
  return std::unique_ptr<H264Writer>(new H264Writer(path, std::move(impl)));
}

void H264Writer::WriteRgb(const uint8_t* rgb) {
  if (!impl_->writer.isOpened()) return;
  // OpenCV wants BGR.
  const cv::Mat in(impl_->height, impl_->width, CV_8UC3, const_cast<uint8_t*>(rgb));
  cv::cvtColor(in, impl_->bgr, cv::COLOR_RGB2BGR);
  impl_->writer.write(impl_->bgr);
  ++frames_;
}

int H264Writer::Close() {
  if (impl_ && impl_->writer.isOpened()) {
    impl_->writer.release();
    std::error_code ec;
    std::filesystem::rename(impl_->partial, path_, ec);
  }
  return frames_;
}

Expected<std::vector<std::string>> WriteCameraVideos(const data::Episode& episode,
                                                     const std::string& stem) {
  std::vector<std::string> written;
  for (const auto& [camera, images] : episode.images) {
    if (images.dims.size() != 4 || images.dims[3] != 3)
      return Status::InvalidArgument("camera '" + camera + "' is not a T×H×W×3 image stream");
    const int frames = static_cast<int>(images.dims[0]);
    const int h = static_cast<int>(images.dims[1]);
    const int w = static_cast<int>(images.dims[2]);
    Expected<std::unique_ptr<H264Writer>> writer =
        H264Writer::Open(stem + "_" + camera + ".mp4", episode.attrs.fps, w, h);
    if (!writer.ok())
      return Status(writer.status().code(),
                    "camera '" + camera + "': " + writer.status().message());
    const size_t frame_bytes = static_cast<size_t>(h) * w * 3;
    for (int t = 0; t < frames; ++t)
      (*writer)->WriteRgb(images.data.data() + static_cast<size_t>(t) * frame_bytes);
    (*writer)->Close();
    written.push_back((*writer)->path());
  }
  return written;
}

}  // namespace wla3::g1sim
