#include "wla3/g1sim/video.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "wla3/g1sim/rollout_video.h"
#include "wla3/g1sim/sim.h"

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

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("wla3-" + name + "-" + std::to_string(getpid()) + ".mp4"))
      .string();
}

// Every frame of `path` (BGR, as OpenCV decodes), read back by OpenCV's FFmpeg backend.
std::vector<cv::Mat> ReadFrames(const std::string& path) {
  cv::VideoCapture in(path, cv::CAP_FFMPEG);
  std::vector<cv::Mat> frames;
  EXPECT_TRUE(in.isOpened()) << path;
  // H.264 ('avc1', its MP4 sample entry), which browsers play; 'mp4v' (MPEG-4 Part 2)
  // they refuse.
  const int fourcc = static_cast<int>(in.get(cv::CAP_PROP_FOURCC));
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(&fourcc), 4), "avc1") << path;
  cv::Mat frame;
  while (in.read(frame)) frames.push_back(frame.clone());
  return frames;
}

TEST(H264Writer, RefusesOddSizesAndNamesTheFile) {
  auto w = H264Writer::Open("/tmp/odd.mp4", 30, 33, 32);
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.status().code(), Code::kInvalidArgument);
  EXPECT_NE(w.status().message().find("/tmp/odd.mp4"), std::string::npos);
  EXPECT_NE(w.status().message().find("33x32"), std::string::npos);
  auto missing = H264Writer::Open("/nonexistent-folder/x.mp4", 30, 32, 32);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), Code::kIoError);
}

Expected<std::unique_ptr<Sim>> MakeSim(const ModelOptions& model) {
  SimOptions so;
  so.model = model;
  return Sim::Create(MakeScene(Task::kStapler, Setting::kStandard, Family::kG1, 7), so);
}

TEST(RolloutVideo, TheRobotsObservationsRenderTheSamePixelsWithAVideoBuffer) {
  const RenderOptions obs;  // 64×64 with depth, as the robot loop renders
  auto plain = MakeSim(ModelOptions{});
  auto wide = MakeSim(VideoModelOptions(RolloutVideoOptions{}, obs));
  ASSERT_TRUE(plain.ok() && wide.ok());
  auto rp = Renderer::Create(**plain, obs);
  auto rw = Renderer::Create(**wide, obs);
  ASSERT_TRUE(rp.ok() && rw.ok());
  for (const std::string& cam : CameraNames()) {
    CameraFrame a, b;
    ASSERT_TRUE((*rp)->Render(cam, Family::kG1, &a).ok());
    ASSERT_TRUE((*rw)->Render(cam, Family::kG1, &b).ok());
    EXPECT_EQ(a.rgb, b.rgb) << cam;
    EXPECT_EQ(a.depth_mm, b.depth_mm) << cam;
  }
}

TEST(RolloutVideo, OneFramePerStepWithTheOverviewBesideTheHeadCamera) {
  RolloutVideoOptions vo;
  auto sim = MakeSim(VideoModelOptions(vo, RenderOptions{}));
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  const std::string path = TempPath("rollout");
  auto video = RolloutVideo::Open(**sim, path, vo);
  ASSERT_TRUE(video.ok()) << video.status().ToString();
  ASSERT_TRUE((*video)->AddFrame("step 0").ok());
  for (int t = 1; t <= 5; ++t) {
    (*sim)->Step((*sim)->HomeAction());
    ASSERT_TRUE((*video)->AddFrame("step " + std::to_string(t), t == 5 ? 1 : 0).ok());
  }
  EXPECT_EQ((*video)->Close(), 6);
  const std::vector<cv::Mat> frames = ReadFrames(path);
  ASSERT_EQ(frames.size(), 6u);
  EXPECT_EQ(frames[0].cols, vo.FrameWidth());
  EXPECT_EQ(frames[0].rows, vo.height);
  // Both views show a scene, not a blank: the overview below the caption band and the
  // enlarged head camera each vary across their pixels.
  cv::Scalar mean, dev;
  cv::meanStdDev(frames[0](cv::Rect(0, 40, vo.overview_width, vo.height - 40)), mean, dev);
  EXPECT_GT(dev[0] + dev[1] + dev[2], 20.0);
  cv::meanStdDev(frames[0](cv::Rect(vo.overview_width, 40, vo.height, vo.height - 60)), mean, dev);
  EXPECT_GT(dev[0] + dev[1] + dev[2], 20.0);
  if (const char* keep = std::getenv("WLA3_KEEP_VIDEO_FRAME")) cv::imwrite(keep, frames.back());
  std::filesystem::remove(path);
}

TEST(RolloutVideo, RefusesABufferTooSmallForTheOverview) {
  auto sim = MakeSim(ModelOptions{});  // 64×64: observations only
  ASSERT_TRUE(sim.ok());
  auto video = RolloutVideo::Open(**sim, TempPath("small"), RolloutVideoOptions{});
  ASSERT_FALSE(video.ok());
  EXPECT_EQ(video.status().code(), Code::kInvalidArgument);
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
