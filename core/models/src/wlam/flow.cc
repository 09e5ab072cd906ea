#include "wla3/models/wlam/flow.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "wla3/common/check.h"

namespace wla3::models::wlam {

std::vector<float> DisFlow(const uint8_t* frame0, const uint8_t* frame1, int width, int height) {
  WLA3_CHECK(width >= 8 && height >= 8) << "DIS flow needs frames of at least 8x8";
  cv::Mat rgb0(height, width, CV_8UC3, const_cast<uint8_t*>(frame0));
  cv::Mat rgb1(height, width, CV_8UC3, const_cast<uint8_t*>(frame1));
  cv::Mat gray0, gray1;
  cv::cvtColor(rgb0, gray0, cv::COLOR_RGB2GRAY);
  cv::cvtColor(rgb1, gray1, cv::COLOR_RGB2GRAY);
  // Small frames: patches of 4 px with stride 2 and a coarsest scale that still has a
  // few patches; the MEDIUM preset's variational refinement smooths the field.
  cv::Ptr<cv::DISOpticalFlow> dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
  dis->setPatchSize(4);
  dis->setPatchStride(2);
  dis->setUseSpatialPropagation(true);
  cv::Mat flow;
  dis->calc(gray0, gray1, flow);
  WLA3_CHECK(flow.type() == CV_32FC2 && flow.isContinuous()) << "unexpected DIS output";
  const float* f = flow.ptr<float>(0);
  return std::vector<float>(f, f + static_cast<size_t>(width) * height * 2);
}

}  // namespace wla3::models::wlam
