#include "wla3/g1sim/video.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include <opencv2/videoio.hpp>

namespace wla3::g1sim {
namespace {

TEST(CameraVideos, OneMp4PerCameraWithEveryFrame) {
  constexpr int kFrames = 6, kSize = 32;
  data::Episode ep;
  ep.attrs.fps = 30;
  for (const char* cam : {"head", "hand_left"}) {
    data::Array<uint8_t> img{{kFrames, kSize, kSize, 3}, {}};
    for (size_t i = 0; i < img.size(); ++i)
      img.data.push_back(static_cast<uint8_t>((i * 13) % 251));
    ep.images[cam] = img;
  }
  const std::string stem =
      (std::filesystem::temp_directory_path() / ("wla3-video-" + std::to_string(getpid())))
          .string();
  auto written = WriteCameraVideos(ep, stem);
  ASSERT_TRUE(written.ok()) << written.status().ToString();
  ASSERT_EQ(written->size(), 2u);
  for (const std::string& path : *written) {
    cv::VideoCapture in(path);
    ASSERT_TRUE(in.isOpened()) << path;
    int frames = 0;
    cv::Mat frame;
    while (in.read(frame)) {
      EXPECT_EQ(frame.cols, kSize);
      EXPECT_EQ(frame.rows, kSize);
      ++frames;
    }
    EXPECT_EQ(frames, kFrames) << path;
    std::filesystem::remove(path);
  }
}

TEST(CameraVideos, RefusesAStreamThatIsNotRgb) {
  data::Episode ep;
  ep.images["head"] = data::Array<uint8_t>{{2, 4, 4}, std::vector<uint8_t>(32, 0)};
  auto written = WriteCameraVideos(ep, "/tmp/wla3-video-bad");
  ASSERT_FALSE(written.ok());
  EXPECT_NE(written.status().message().find("camera 'head'"), std::string::npos);
}

}  // namespace
}  // namespace wla3::g1sim
