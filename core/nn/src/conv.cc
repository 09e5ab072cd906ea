#include "wla3/nn/conv.h"

#include "wla3/common/check.h"

namespace wla3::nn {

Conv2d::Conv2d(ParameterArena& arena, const std::string& prefix, const Conv2dOptions& o)
    : options_(o) {
  WLA3_CHECK(o.in >= 1 && o.out >= 1 && o.kernel >= 1 && o.stride >= 1 && o.pad >= 0 &&
             o.pad < o.kernel)
      << prefix << ": Conv2d " << o.in << " -> " << o.out << " kernel " << o.kernel << " stride "
      << o.stride << " pad " << o.pad;
  // Linear's init bound 1/sqrt(in) with in = the fan-in kernel^2 * channels is Conv2d's.
  proj_ = Linear(arena, prefix, int64_t(o.kernel) * o.kernel * o.in, o.out);
}

Tensor Conv2d::Forward(const Tensor& x) const {
  WLA3_CHECK(x.rank() == 4 && x.dim(3) == options_.in)
      << "Conv2d wants [B, H, W, " << options_.in << "], got " << x.shape().ToString();
  const int64_t b = x.dim(0), k = options_.kernel, s = options_.stride, p = options_.pad;
  const int64_t ho = (x.dim(1) + 2 * p - k) / s + 1, wo = (x.dim(2) + 2 * p - k) / s + 1;
  Tensor y = proj_.Forward(tensor::Im2Col(x, options_.kernel, options_.stride, options_.pad));
  return tensor::Reshape(y, {b, ho, wo, options_.out});
}

Tensor SpatialSoftmax(const Tensor& features) {
  WLA3_CHECK(features.rank() == 4 && features.dim(1) >= 1 && features.dim(2) >= 1)
      << "SpatialSoftmax wants [B, H, W, K], got " << features.shape().ToString();
  const int64_t b = features.dim(0), h = features.dim(1), w = features.dim(2), k = features.dim(3);
  // The coordinate of each position: [H*W, 2] (x, y).
  std::vector<float> grid(size_t(h * w * 2));
  auto coord = [](int64_t i, int64_t n) {
    return n == 1 ? 0.0f : -1.0f + 2.0f * float(i) / float(n - 1);
  };
  for (int64_t y = 0; y < h; ++y) {
    for (int64_t x = 0; x < w; ++x) {
      grid[size_t((y * w + x) * 2)] = coord(x, w);
      grid[size_t((y * w + x) * 2 + 1)] = coord(y, h);
    }
  }
  Tensor scores = tensor::Transpose(tensor::Reshape(features, {b, h * w, k}), 1, 2);  // [B, K, HW]
  return tensor::MatMul(tensor::Softmax(scores), Tensor::FromVector({h * w, 2}, grid));
}

KeypointEncoder::KeypointEncoder(ParameterArena& arena, const std::string& prefix,
                                 const KeypointEncoderOptions& o)
    : options_(o) {
  WLA3_CHECK(o.channels >= 1 && (o.first_stride == 1 || o.first_stride == 2) &&
             o.height >= 4 * o.first_stride && o.width >= 4 * o.first_stride && !o.widths.empty() &&
             o.keypoints >= 1)
      << prefix << ": keypoint encoder of " << o.channels << "x" << o.height << "x" << o.width
      << " to " << o.keypoints << " keypoints, first stride " << o.first_stride;
  int64_t in = o.channels;
  for (size_t i = 0; i < o.widths.size(); ++i) {
    convs_.emplace_back(arena, prefix + ".conv." + std::to_string(i),
                        Conv2dOptions{.in = in,
                                      .out = o.widths[i],
                                      .kernel = 3,
                                      .stride = i == 0   ? o.first_stride
                                                : i == 1 ? 2
                                                         : 1,
                                      .pad = 1});
    in = o.widths[i];
  }
  score_ = Conv2d(arena, prefix + ".score",
                  Conv2dOptions{.in = in, .out = o.keypoints, .kernel = 1, .stride = 1, .pad = 0});
}

Tensor KeypointEncoder::Forward(const Tensor& images) const {
  WLA3_CHECK(images.rank() == 4 && images.dim(1) == options_.channels &&
             images.dim(2) == options_.height && images.dim(3) == options_.width)
      << "KeypointEncoder wants [B, " << options_.channels << ", " << options_.height << ", "
      << options_.width << "], got " << images.shape().ToString();
  Tensor h = tensor::Permute(images, {0, 2, 3, 1});  // channels-last
  for (const Conv2d& conv : convs_) h = tensor::Relu(conv.Forward(h));
  return SpatialSoftmax(score_.Forward(h));
}

}  // namespace wla3::nn
