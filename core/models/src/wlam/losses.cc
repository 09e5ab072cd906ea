#include "wla3/models/wlam/losses.h"

#include "wla3/common/check.h"

namespace wla3::models::wlam {

using tensor::Shape;

const char* BranchName(int branch) {
  static const char* kNames[kNumBranches] = {"pixel",      "flow", "depth",  "state",
                                             "flow_patch", "kl",   "overlap"};
  WLA3_CHECK(branch >= 0 && branch < kNumBranches) << "branch " << branch;
  return kNames[branch];
}

namespace {

void Accumulate(LossTerm* total, const LossTerm& term) {
  if (term.count <= 0) return;
  total->numerator =
      total->numerator.defined() ? tensor::Add(total->numerator, term.numerator) : term.numerator;
  total->count += term.count;
}

// Masked sum of squared errors of pred against target; the mask broadcasts to pred.
LossTerm SquaredErrorTerm(const Tensor& pred, const Tensor& target, const Tensor& mask) {
  WLA3_CHECK(target.shape() == pred.shape()) << "prediction and target differ in shape";
  LossTerm t;
  t.count = tensor::MaskCount(mask, pred.shape());
  if (t.count > 0) t.numerator = tensor::MaskedSquaredErrorSum(pred, target, mask);
  return t;
}

}  // namespace

LossTerm PatchTerm(const Tensor& pred, const Tensor& target_images, int patch,
                   const std::vector<float>& sample_mask) {
  const int64_t n = target_images.dim(0);
  WLA3_CHECK_EQ(static_cast<int64_t>(sample_mask.size()), n);
  return SquaredErrorTerm(pred, tensor::Patchify(target_images, patch),
                          Tensor::FromVector({n, 1, 1}, sample_mask));
}

std::array<LossTerm, kNumReconstruction> ReconstructionLosses(const WlamOptions& options,
                                                              const TransitionBatch& b,
                                                              const DecoderOutput& decoded) {
  std::array<LossTerm, kNumReconstruction> terms;
  const int64_t n = b.n, hw = options.image_size;
  const int p = static_cast<int>(options.patch);
  for (int s = 0; s < kNumCameraSlots; ++s) {
    if (!decoded.pixels[s].defined()) continue;
    Accumulate(&terms[kPixel],
               PatchTerm(decoded.pixels[s], Tensor::FromVector({n, 3, hw, hw}, b.image1[s]), p,
                         b.camera_recorded[s]));
    Accumulate(&terms[kFlow],
               PatchTerm(decoded.flow[s], Tensor::FromVector({n, 2, hw, hw}, b.flow[s]), p,
                         b.flow_recorded[s]));
    if (decoded.flow_patch[s].defined()) {
      const Tensor& pred = decoded.flow_patch[s];
      Accumulate(&terms[kFlowPatch],
                 SquaredErrorTerm(pred, Tensor::FromVector(pred.shape(), b.flow_patch[s]),
                                  Tensor::FromVector({n, 1, 1}, b.flow_recorded[s])));
    }
    Accumulate(&terms[kDepth],
               PatchTerm(decoded.depth[s], Tensor::FromVector({n, 1, hw, hw}, b.depth1[s]), p,
                         b.depth_recorded[s]));
  }
  if (decoded.state.defined()) {
    std::vector<float> m(b.state_dims);
    for (int64_t i = 0; i < n; ++i)
      for (int j = 0; j < kStateDim; ++j) m[i * kStateDim + j] *= b.state_recorded[i];
    terms[kState] =
        SquaredErrorTerm(decoded.state, Tensor::FromVector({n, kStateDim}, b.state_change),
                         Tensor::FromVector({n, kStateDim}, m));
  }
  return terms;
}

LossTerm KlTerm(const Tensor& mu, const Tensor& logvar, const std::vector<float>& mask) {
  const int64_t n = mu.dim(0);
  WLA3_CHECK_EQ(static_cast<int64_t>(mask.size()), n);
  LossTerm t;
  for (float m : mask) t.count += m;
  if (t.count > 0)
    t.numerator = tensor::SumAll(
        tensor::Mul(tensor::GaussianKlToStandardNormal(mu, logvar), Tensor::FromVector({n}, mask)));
  return t;
}

LossTerm OverlapTerm(const Tensor& a, const Tensor& b, const std::vector<float>& mask,
                     float eps_cos) {
  WLA3_CHECK(a.shape() == b.shape() && a.rank() == 2) << "overlap: a and b must be [n, d]";
  const int64_t n = a.dim(0);
  WLA3_CHECK_EQ(static_cast<int64_t>(mask.size()), n);
  LossTerm t;
  for (float m : mask) t.count += m;
  if (t.count <= 0) return t;
  Tensor dot = tensor::Sum(tensor::Mul(a, b), {1});
  Tensor na = tensor::Sqrt(tensor::AddScalar(tensor::Sum(tensor::Square(a), {1}), 1e-20f));
  Tensor nb = tensor::Sqrt(tensor::AddScalar(tensor::Sum(tensor::Square(b), {1}), 1e-20f));
  Tensor cos = tensor::Div(dot, tensor::AddScalar(tensor::Mul(na, nb), eps_cos));
  t.numerator = tensor::SumAll(
      tensor::Mul(tensor::AddScalar(tensor::Neg(cos), 1.0f), Tensor::FromVector({n}, mask)));
  return t;
}

}  // namespace wla3::models::wlam
