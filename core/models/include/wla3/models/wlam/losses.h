// WLAM loss terms (paper Appendix A, "Reconstruction and Temporal Sampling", and §3.1
// "Regularization and Training Objective"). Every term is returned as a numerator (a
// rank-0 tensor on the tape) and its local count, so that data-parallel training can
// divide by the global count (DESIGN.md §5): L = sum over ranks of numerator / sum of
// counts.
//
//   pixel  sum over recorded cameras and pixels of (x^_{t+h} - x_{t+h})^2;
//          count = recorded camera pixels x 3 channels
//   flow   the same over DIS optical flow t -> t+h (2 channels), recorded cameras
//   flow_patch  the same over the flow averaged over each patch, in units of its spread
//          (TransitionBatch::flow_patch); count = recorded camera patches x 2
//   depth  the same over simulator depth at t+h (1 channel), cameras with depth
//   state  sum over recorded state dims of (r^_{t+h} - r_{t+h})^2; count = those dims
//   kl     sum over samples of KL(N(mu, sigma^2) || N(0, I)) (summed over the 32 dims);
//          count = samples
//   overlap sum over pairs of 1 - mu_a.mu_b / (|mu_a| |mu_b| + eps_cos); count = pairs
//
// Feature terms (LPIPS, DINOv2, VGGT in the paper) need pretrained networks, which
// cannot be fetched here; they are an extension point (docs/wlam.md): a provider maps
// endpoint frames to feature targets and adds one more term of this numerator/count
// form. None is computed or faked.
#pragma once

#include <array>
#include <vector>

#include "wla3/models/wlam/wlam.h"

namespace wla3::models::wlam {

struct LossTerm {
  Tensor numerator;  // rank 0; undefined when count == 0
  double count = 0;  // local denominator
  float Value() const { return count > 0 ? numerator.item() / static_cast<float>(count) : 0.0f; }
};

// The reconstruction branches come first (kNumReconstruction of them).
enum Branch { kPixel = 0, kFlow, kDepth, kState, kFlowPatch, kKl, kOverlap, kNumBranches };
inline constexpr int kNumReconstruction = kFlowPatch + 1;
const char* BranchName(int branch);

// The reconstruction terms of one decoded batch, indexed by Branch.
std::array<LossTerm, kNumReconstruction> ReconstructionLosses(const WlamOptions& options,
                                                              const TransitionBatch& batch,
                                                              const DecoderOutput& decoded);

// Masked sum of squared errors between per-camera patch predictions [n, P, C p p] and
// the target images [n, C, H, W] patchified; mask [n] per sample.
LossTerm PatchTerm(const Tensor& pred, const Tensor& target_images, int patch,
                   const std::vector<float>& sample_mask);

// sum_i mask_i * KL(N(mu_i, exp(logvar_i)) || N(0, I)); count = sum of mask.
LossTerm KlTerm(const Tensor& mu, const Tensor& logvar, const std::vector<float>& mask);

// sum_i mask_i * (1 - a_i.b_i / (|a_i| |b_i| + eps_cos)), a, b: [n, d]; count = sum of mask.
// The norms are sqrt(|a|^2 + 1e-20) so that the gradient is finite at a = 0.
LossTerm OverlapTerm(const Tensor& a, const Tensor& b, const std::vector<float>& mask,
                     float eps_cos = 1e-6f);

}  // namespace wla3::models::wlam
