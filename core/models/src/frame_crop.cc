#include "wla3/models/frame_crop.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <vector>

#include "wla3/common/check.h"

namespace wla3::models {

Status FrameCrop::Validate() const {
  auto in_unit = [](float v) { return std::isfinite(v) && v >= 0.0f && v <= 1.0f; };
  if (!in_unit(left) || !in_unit(top) || !in_unit(right) || !in_unit(bottom)) {
    return Status::InvalidArgument("crop " + ToString() + ": every bound must be in [0, 1]");
  }
  if (left >= right || top >= bottom) {
    return Status::InvalidArgument("crop " + ToString() + ": needs left < right and top < bottom");
  }
  return Status::Ok();
}

Expected<FrameCrop> FrameCrop::Parse(const std::string& text) {
  FrameCrop c;
  if (text.empty()) return c;
  std::vector<float> v;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    char* end = nullptr;
    const float f = std::strtof(item.c_str(), &end);
    if (item.empty() || end == item.c_str() || *end != '\0') {
      return Status::InvalidArgument("crop '" + text + "': '" + item + "' is not a number");
    }
    v.push_back(f);
  }
  if (v.size() != 4) {
    return Status::InvalidArgument("crop '" + text +
                                   "': needs four fractions left,top,right,bottom, got " +
                                   std::to_string(v.size()));
  }
  c = FrameCrop{v[0], v[1], v[2], v[3]};
  WLA3_RETURN_IF_ERROR(c.Validate());
  return c;
}

std::string FrameCrop::ToString() const {
  if (IsWhole()) return "";
  // %.9g: enough digits that strtof reads back the same float.
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.9g,%.9g,%.9g,%.9g", left, top, right, bottom);
  return buf;
}

void CropResizeRgb(const uint8_t* src, int height, int width, const FrameCrop& crop, int size,
                   uint8_t* dst) {
  WLA3_CHECK(height >= 1 && width >= 1 && size >= 1) << "CropResizeRgb: empty frame";
  auto box = [](float lo, float hi, int n, int* b0, int* b1) {
    *b0 = std::clamp(static_cast<int>(std::floor(lo * static_cast<float>(n))), 0, n - 1);
    *b1 = std::clamp(static_cast<int>(std::ceil(hi * static_cast<float>(n))), *b0 + 1, n);
  };
  int bx0, bx1, by0, by1;
  box(crop.left, crop.right, width, &bx0, &bx1);
  box(crop.top, crop.bottom, height, &by0, &by1);
  const int bw = bx1 - bx0, bh = by1 - by0;
  for (int y = 0; y < size; ++y) {
    const int y0 = by0 + y * bh / size, y1 = std::max(y0 + 1, by0 + (y + 1) * bh / size);
    for (int x = 0; x < size; ++x) {
      const int x0 = bx0 + x * bw / size, x1 = std::max(x0 + 1, bx0 + (x + 1) * bw / size);
      for (int c = 0; c < 3; ++c) {
        int sum = 0;
        for (int yy = y0; yy < y1; ++yy) {
          for (int xx = x0; xx < x1; ++xx) sum += src[(yy * width + xx) * 3 + c];
        }
        const int count = (y1 - y0) * (x1 - x0);
        dst[(y * size + x) * 3 + c] = static_cast<uint8_t>((sum + count / 2) / count);
      }
    }
  }
}

}  // namespace wla3::models
