// PNG contact sheets through OpenCV (kept in its own file: OpenCV headers are heavy).
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "wla3/g1sim/renderer.h"

namespace wla3::g1sim {

Status WriteContactSheet(const std::string& path, const std::vector<std::vector<CameraFrame>>& rows,
                         int scale) {
  if (rows.empty() || rows[0].empty()) return Status::InvalidArgument("contact sheet: no images");
  if (scale < 1 || scale > 16) return Status::InvalidArgument("contact sheet: scale must be 1..16");
  const int w = rows[0][0].width, h = rows[0][0].height;
  size_t cols = 0;
  for (const auto& r : rows) {
    size_t c = 0;
    for (const auto& f : r) c += f.depth_mm.empty() ? 1 : 2;
    cols = std::max(cols, c);
  }
  cv::Mat sheet(static_cast<int>(rows.size()) * h, static_cast<int>(cols) * w, CV_8UC3,
                cv::Scalar(255, 255, 255));
  for (size_t r = 0; r < rows.size(); ++r) {
    int c = 0;
    std::vector<const CameraFrame*> depth;
    for (const auto& f : rows[r]) {
      if (f.width != w || f.height != h)
        return Status::InvalidArgument("contact sheet: all images must have one size");
      cv::Mat rgb(h, w, CV_8UC3, const_cast<uint8_t*>(f.rgb.data()));
      cv::Mat bgr;
      cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
      bgr.copyTo(sheet(cv::Rect(c++ * w, static_cast<int>(r) * h, w, h)));
      if (!f.depth_mm.empty()) depth.push_back(&f);
    }
    for (const CameraFrame* f : depth) {
      // Depth as grey: near (0.1 m) white .. far (2.5 m) black; no return is black.
      cv::Mat d(h, w, CV_16UC1, const_cast<uint16_t*>(f->depth_mm.data()));
      cv::Mat g;
      d.convertTo(g, CV_32F);
      g = 255.0 * (2500.0 - g) / 2400.0;
      cv::Mat g8;
      g.convertTo(g8, CV_8U);
      g8.setTo(0, d == 0);
      cv::Mat g3;
      cv::cvtColor(g8, g3, cv::COLOR_GRAY2BGR);
      g3.copyTo(sheet(cv::Rect(c++ * w, static_cast<int>(r) * h, w, h)));
    }
  }
  cv::Mat big;
  cv::resize(sheet, big, cv::Size(), scale, scale, cv::INTER_NEAREST);
  try {
    if (!cv::imwrite(path, big)) return Status::IoError("cannot write " + path);
  } catch (const cv::Exception& e) {
    return Status::IoError("cannot write " + path + ": " + e.what());
  }
  return Status::Ok();
}

}  // namespace wla3::g1sim
