#include "wla3/g1sim/rollout_video.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>

namespace wla3::g1sim {

Status RolloutVideoOptions::Validate() const {
  if (overview_width < 16 || overview_width > 2048 || overview_width % 2)
    return Status::InvalidArgument("RolloutVideoOptions: overview_width must be even, 16..2048");
  if (height < 16 || height > 2048 || height % 2)
    return Status::InvalidArgument("RolloutVideoOptions: height must be even, 16..2048");
  if (head_pixels < 8 || head_pixels > 2048)
    return Status::InvalidArgument("RolloutVideoOptions: head_pixels must be within 8..2048");
  if (!(fps > 0)) return Status::InvalidArgument("RolloutVideoOptions: fps must be > 0");
  return Status::Ok();
}

ModelOptions VideoModelOptions(const RolloutVideoOptions& video, const RenderOptions& observation) {
  ModelOptions m;
  m.render_width = std::max({video.overview_width, video.head_pixels, observation.width});
  m.render_height = std::max({video.height, video.head_pixels, observation.height});
  return m;
}

RolloutVideo::~RolloutVideo() { Close(); }

Expected<std::unique_ptr<RolloutVideo>> RolloutVideo::Open(const Sim& sim, const std::string& path,
                                                           const RolloutVideoOptions& options) {
  WLA3_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<RolloutVideo> v(new RolloutVideo());
  v->options_ = options;
  RenderOptions wide{options.overview_width, options.height, /*depth=*/false};
  WLA3_ASSIGN_OR_RETURN(v->overview_, Renderer::Create(sim, wide));
  RenderOptions head{options.head_pixels, options.head_pixels, /*depth=*/false};
  WLA3_ASSIGN_OR_RETURN(v->head_, Renderer::Create(sim, head));
  WLA3_ASSIGN_OR_RETURN(v->writer_,
                        H264Writer::Open(path, options.fps, options.FrameWidth(), options.height));
  v->rgb_.resize(static_cast<size_t>(options.FrameWidth()) * options.height * 3);
  return v;
}

Status RolloutVideo::AddFrame(const std::string& caption, int outcome) {
  const int h = options_.height, ow = options_.overview_width, w = options_.FrameWidth();
  WLA3_RETURN_IF_ERROR(overview_->Render(kOverviewCamera, Family::kG1, &overview_frame_));
  WLA3_RETURN_IF_ERROR(head_->Render("head", Family::kG1, &head_frame_));
  cv::Mat frame(h, w, CV_8UC3, rgb_.data());
  const cv::Mat overview(h, ow, CV_8UC3, overview_frame_.rgb.data());
  overview.copyTo(frame(cv::Rect(0, 0, ow, h)));
  const cv::Mat head(options_.head_pixels, options_.head_pixels, CV_8UC3, head_frame_.rgb.data());
  cv::Mat right = frame(cv::Rect(ow, 0, h, h));
  // Nearest neighbour: the pixels the policy got, not a smoothed picture of them.
  cv::resize(head, right, cv::Size(h, h), 0, 0, cv::INTER_NEAREST);
  // Caption on a dark band so it reads over any tablecloth (the buffer is RGB).
  const int band = std::max(14, h / 14);
  cv::rectangle(frame, cv::Rect(0, 0, w, band), cv::Scalar(20, 20, 20), cv::FILLED);
  const cv::Scalar colour = outcome > 0   ? cv::Scalar(90, 230, 90)
                            : outcome < 0 ? cv::Scalar(240, 80, 70)
                                          : cv::Scalar(235, 235, 235);
  cv::putText(frame, caption, cv::Point(4, band - 4), cv::FONT_HERSHEY_SIMPLEX, band / 36.0, colour,
              1, cv::LINE_AA);
  cv::putText(frame, "policy's head camera", cv::Point(ow + 4, h - 6), cv::FONT_HERSHEY_SIMPLEX,
              band / 40.0, cv::Scalar(235, 235, 235), 1, cv::LINE_AA);
  writer_->WriteRgb(rgb_.data());
  return Status::Ok();
}

int RolloutVideo::Close() { return writer_ ? writer_->Close() : 0; }

}  // namespace wla3::g1sim
