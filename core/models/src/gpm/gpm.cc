#include "wla3/models/gpm/gpm.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>

#include "wla3/common/check.h"
#include "wla3/models/gpm/tokenizer.h"

namespace wla3::models::gpm {

using tensor::Shape;

bool IsRelativeActionCoordinate(int embodiment, int j) {
  switch (embodiment) {
    case 0:
      return j >= 0 && j < 14;
    case 2:
      return j >= 1 && j <= 3;
  }
  return false;
}

GpmBatch::GpmBatch(const GpmOptions& o, int64_t n_) : n(n_) {
  const size_t nn = static_cast<size_t>(n);
  const size_t frame = static_cast<size_t>(3 * o.image_size * o.image_size);
  for (auto& im : images) im.assign(nn * frame, 0.0f);
  camera_present.assign(nn * kNumCameraSlots, 0.0f);
  words.assign(nn * static_cast<size_t>(o.max_words), Tokenizer::kPadId);
  state.assign(nn * kPolicyStateDim, 0.0f);
  latents.assign(nn * kChunkSteps * kLatentDim, 0.0f);
  latent_mask.assign(nn * kChunkSteps, 0.0f);
  actions.assign(nn * kChunkSteps * kActionDim, 0.0f);
  action_mask.assign(nn * kChunkSteps * kActionDim, 0.0f);
  c_seg.assign(nn * static_cast<size_t>(o.sla_dim), 0.0f);
  sla_mask.assign(nn, 0.0f);
  if (o.locate_object) {
    object_position.assign(nn * 3, 0.0f);
    object_mask.assign(nn, 0.0f);
  }
  tau.assign(nn, 0.5f);
  noise.assign(nn * kChunkSteps * static_cast<size_t>(o.chunk_width()), 0.0f);
}

int GpmBatch::primary_slot(int64_t i) const {
  for (int s = 0; s < kNumCameraSlots; ++s) {
    if (camera_present[static_cast<size_t>(i * kNumCameraSlots + s)] > 0.5f) return s;
  }
  return 0;
}

GpmModel::GpmModel(nn::ParameterArena& arena, const GpmOptions& o) : options_(o), arena_(&arena) {
  WLA3_CHECK(o.Validate().ok()) << o.Validate().ToString();
  const int64_t D = o.dim, E = o.expert_dim;
  if (o.HasWorldModel()) wm_.emplace(arena, o.world_model);
  for (int s = 0; s < kNumCameraSlots; ++s) {
    patch_[s] = nn::PatchEmbed(
        arena, "gpm.vlm.patch." + std::to_string(s),
        {.channels = 3, .height = o.image_size, .width = o.image_size, .patch = o.patch, .dim = D});
    if (o.keypoints > 0) {
      const std::string prefix = "gpm.vlm.keypoints." + std::to_string(s);
      keypoint_stem_[s] = nn::KeypointEncoder(arena, prefix,
                                              {.height = o.image_size,
                                               .width = o.image_size,
                                               .keypoints = o.keypoints,
                                               .first_stride = static_cast<int>(o.stem_stride)});
      keypoint_token_[s] = nn::Linear(arena, prefix + ".token", 2 * o.keypoints, D);
    }
  }
  words_ = arena.Add("gpm.vlm.words", {o.vocabulary_size(), D}, nn::Init::Normal(0.0f, 0.02f));
  word_pos_ = arena.Add("gpm.vlm.word_pos", {o.max_words, D}, nn::Init::Normal(0.0f, 0.02f));
  for (int i = 0; i < o.vlm_layers; ++i) {
    vlm_blocks_.emplace_back(arena, "gpm.vlm.blocks." + std::to_string(i),
                             nn::TransformerBlockOptions{.dim = D, .num_heads = o.num_heads});
  }
  vlm_norm_ = nn::LayerNorm(arena, "gpm.vlm.norm", D);
  if (o.HasSemantic()) {
    q_sem_ = arena.Add("gpm.sem.query", {1, D}, nn::Init::Normal(0.0f, 0.02f));
    sem_head_ = nn::Linear(arena, "gpm.sem.head", D, o.sla_dim);
  }
  if (o.locate_object) object_head_ = nn::Linear(arena, "gpm.locate.head", D, 3);
  if (o.HasWorldModel()) {
    wm_proj_ = nn::Linear(arena, "gpm.wm.proj", o.world_model.dim, D);
    wm_norm_ = nn::LayerNorm(arena, "gpm.wm.norm", D);
  }
  state_proj_ = nn::Linear(arena, "gpm.expert.state", kPolicyStateDim, D);
  in_proj_ = nn::Linear(arena, "gpm.expert.in", o.chunk_width(), E);
  step_pos_ = arena.Add("gpm.expert.step_pos", {kChunkSteps, E}, nn::Init::Normal(0.0f, 0.02f));
  time_fc1_ = nn::Linear(arena, "gpm.expert.time.fc1", E, E);
  time_fc2_ = nn::Linear(arena, "gpm.expert.time.fc2", E, E);
  for (int i = 0; i < o.expert_layers; ++i) {
    expert_.emplace_back(
        arena, "gpm.expert.blocks." + std::to_string(i),
        nn::PerceiverBlockOptions{.dim = E, .context_dim = D, .num_heads = o.num_heads});
  }
  out_norm_ = nn::LayerNorm(arena, "gpm.expert.out_norm", E);
  out_proj_ = nn::Linear(arena, "gpm.expert.out", E, o.chunk_width());
  state_mean_ = arena.Add("gpm.norm.state_mean", {kNumEmbodiments, kPolicyStateDim},
                          nn::Init::Zeros(), false);
  state_std_ =
      arena.Add("gpm.norm.state_std", {kNumEmbodiments, kPolicyStateDim}, nn::Init::Ones(), false);
  action_mean_ =
      arena.Add("gpm.norm.action_mean", {kNumEmbodiments, kActionDim}, nn::Init::Zeros(), false);
  action_std_ =
      arena.Add("gpm.norm.action_std", {kNumEmbodiments, kActionDim}, nn::Init::Ones(), false);
  latent_mean_ = arena.Add("gpm.norm.latent_mean", {1, kLatentDim}, nn::Init::Zeros(), false);
  latent_std_ = arena.Add("gpm.norm.latent_std", {1, kLatentDim}, nn::Init::Ones(), false);
  if (o.locate_object) {
    object_mean_ = arena.Add("gpm.norm.object_mean", {1, 3}, nn::Init::Zeros(), false);
    object_std_ = arena.Add("gpm.norm.object_std", {1, 3}, nn::Init::Ones(), false);
  }
  arena.SetFrozen("gpm.norm.");
  // LAC-WM is trained in its own stage and frozen here (paper §3.2).
  if (o.HasWorldModel()) arena.SetFrozen("lacwm.");
}

float* GpmModel::Row(nn::ParamId id, int row) {
  const nn::ParamInfo& p = arena_->info(id);
  return arena_->data() + p.offset + static_cast<size_t>(row) * static_cast<size_t>(p.shape.dim(1));
}
const float* GpmModel::Row(nn::ParamId id, int row) const {
  const nn::ParamInfo& p = arena_->info(id);
  return arena_->data() + p.offset + static_cast<size_t>(row) * static_cast<size_t>(p.shape.dim(1));
}
const float* GpmModel::state_mean(int e) const { return Row(state_mean_, e); }
const float* GpmModel::state_std(int e) const { return Row(state_std_, e); }
const float* GpmModel::action_mean(int e) const { return Row(action_mean_, e); }
const float* GpmModel::action_std(int e) const { return Row(action_std_, e); }
const float* GpmModel::latent_mean() const { return Row(latent_mean_, 0); }
const float* GpmModel::latent_std() const { return Row(latent_std_, 0); }
const float* GpmModel::object_mean() const { return Row(object_mean_, 0); }
const float* GpmModel::object_std() const { return Row(object_std_, 0); }

namespace {
void CopyStats(float* m, float* s, const float* mean, const float* std, int n) {
  for (int j = 0; j < n; ++j) {
    WLA3_CHECK_GT(std[j], 0.0f);
    m[j] = mean[j];
    s[j] = std[j];
  }
}
}  // namespace

void GpmModel::SetStateStatistics(int e, const float* mean, const float* std) {
  CopyStats(Row(state_mean_, e), Row(state_std_, e), mean, std, kPolicyStateDim);
}
void GpmModel::SetActionStatistics(int e, const float* mean, const float* std) {
  CopyStats(Row(action_mean_, e), Row(action_std_, e), mean, std, kActionDim);
}
void GpmModel::SetLatentStatistics(const float* mean, const float* std) {
  CopyStats(Row(latent_mean_, 0), Row(latent_std_, 0), mean, std, kLatentDim);
}
void GpmModel::SetObjectStatistics(const float* mean, const float* std) {
  CopyStats(Row(object_mean_, 0), Row(object_std_, 0), mean, std, 3);
}

GpmModel::Context GpmModel::Encode(const GpmBatch& b) const {
  const GpmOptions& o = options_;
  const int64_t n = b.n, S = o.image_size, P = o.patches(), W = o.max_words, D = o.dim;
  const int64_t C = o.camera_tokens();
  const bool keypoints = o.keypoints > 0;
  std::vector<Tensor> parts;
  std::vector<float> keep;
  const bool sem = o.HasSemantic();
  const int64_t L = C + W + (sem ? 1 : 0);
  keep.assign(static_cast<size_t>(n * L), 0.0f);
  std::array<Tensor, kNumCameraSlots> frames;
  for (int s = 0; s < kNumCameraSlots; ++s) {
    frames[s] = Tensor::FromVector({n, 3, S, S}, b.images[s]);
    parts.push_back(patch_[s].Forward(frames[s]));
  }
  if (keypoints) {
    for (int s = 0; s < kNumCameraSlots; ++s) {
      Tensor kp = tensor::Reshape(keypoint_stem_[s].Forward(frames[s]), {n, 1, 2 * o.keypoints});
      parts.push_back(keypoint_token_[s].Forward(kp));
    }
  }
  Tensor w = tensor::Reshape(tensor::IndexSelect(arena_->View(words_), 0, b.words), {n, W, D});
  parts.push_back(tensor::Add(w, arena_->View(word_pos_)));
  if (sem) {
    parts.push_back(tensor::Add(Tensor::Zeros({n, 1, D}), arena_->View(q_sem_)));
  }
  for (int64_t i = 0; i < n; ++i) {
    float* k = keep.data() + i * L;
    for (int s = 0; s < kNumCameraSlots; ++s) {
      const float present = b.camera_present[static_cast<size_t>(i * kNumCameraSlots + s)];
      for (int64_t p = 0; p < P; ++p) k[s * P + p] = present > 0.5f ? 1.0f : 0.0f;
      if (keypoints) k[kNumCameraSlots * P + s] = present > 0.5f ? 1.0f : 0.0f;
    }
    for (int64_t j = 0; j < W; ++j) {
      k[C + j] = b.words[static_cast<size_t>(i * W + j)] != Tokenizer::kPadId;
    }
    if (sem) k[L - 1] = 1.0f;
  }
  Tensor vlm_keep = Tensor::FromVector({n, 1, L}, keep);
  Tensor h = tensor::Concat(parts, 1);
  for (const nn::TransformerBlock& block : vlm_blocks_) h = block.Forward(h, {vlm_keep, false});
  h = vlm_norm_.Forward(h);

  Context ctx;
  if (sem)
    ctx.c_hat = tensor::Reshape(sem_head_.Forward(tensor::Slice(h, 1, L - 1, 1)), {n, o.sla_dim});
  if (o.locate_object) {
    // The head camera's (slot 0) keypoint token follows every slot's patches.
    const int64_t head_keypoint = kNumCameraSlots * P;
    ctx.object_hat =
        tensor::Reshape(object_head_.Forward(tensor::Slice(h, 1, head_keypoint, 1)), {n, 3});
  }
  std::vector<Tensor> ctx_parts = {h};
  std::vector<Tensor> keep_parts = {vlm_keep};
  if (wm_) {
    // H^wm from the primary camera of each sample (the frame LAC-WM was trained on).
    const int64_t frame = 3 * S * S;
    std::vector<float> primary(static_cast<size_t>(n * frame));
    for (int64_t i = 0; i < n; ++i) {
      const std::vector<float>& src = b.images[static_cast<size_t>(b.primary_slot(i))];
      std::copy(src.begin() + i * frame, src.begin() + (i + 1) * frame,
                primary.begin() + i * frame);
    }
    std::vector<int64_t> wm_words(static_cast<size_t>(n * o.world_model.max_words),
                                  Tokenizer::kPadId);
    for (int64_t i = 0; i < n; ++i) {
      for (int j = 0; j < std::min(o.world_model.max_words, o.max_words); ++j) {
        wm_words[static_cast<size_t>(i * o.world_model.max_words + j)] =
            b.words[static_cast<size_t>(i * W + j)];
      }
    }
    Tensor h_wm;
    {
      // Frozen: no gradient flows into LAC-WM, so its activations need not be recorded.
      tensor::NoGradGuard no_grad;
      h_wm = wm_->FirstFrameFeatures(Tensor::FromVector({n, 3, S, S}, primary), wm_words);
    }
    ctx_parts.push_back(wm_norm_.Forward(wm_proj_.Forward(h_wm)));
    keep_parts.push_back(Tensor::Full({n, 1, h_wm.dim(1)}, 1.0f));
  }
  ctx_parts.push_back(tensor::Reshape(
      state_proj_.Forward(Tensor::FromVector({n, kPolicyStateDim}, b.state)), {n, 1, D}));
  keep_parts.push_back(Tensor::Full({n, 1, 1}, 1.0f));
  ctx.tokens = tensor::Concat(ctx_parts, 1);
  ctx.keep = tensor::Concat(keep_parts, 2);
  return ctx;
}

Tensor GpmModel::Velocity(const Context& ctx, const Tensor& x,
                          const std::vector<float>& tau) const {
  const int64_t n = x.dim(0), E = options_.expert_dim;
  Tensor t = Tensor::FromVector({n}, tau);
  Tensor temb = time_fc2_.Forward(time_fc1_.ForwardGelu(nn::SinusoidalTimeEmbedding(t, E)));
  Tensor q = tensor::Add(tensor::Add(in_proj_.Forward(x), arena_->View(step_pos_)),
                         tensor::Reshape(temb, {n, 1, E}));
  for (const nn::PerceiverBlock& block : expert_)
    q = block.Forward(q, ctx.tokens, {ctx.keep, false});
  return out_proj_.Forward(out_norm_.Forward(q));
}

GpmForward GpmModel::Forward(const GpmBatch& b) const {
  const int64_t n = b.n, Wc = options_.chunk_width();
  Tensor target = Tensor::FromVector({n, kChunkSteps, kActionDim}, b.actions);
  if (options_.HasLatentBranch()) {
    target =
        tensor::Concat({Tensor::FromVector({n, kChunkSteps, kLatentDim}, b.latents), target}, 2);
  }
  Tensor eps = Tensor::FromVector({n, kChunkSteps, Wc}, b.noise);
  Tensor tau = Tensor::FromVector({n, 1, 1}, b.tau);
  Tensor x = tensor::Add(tensor::Mul(tensor::AddScalar(tensor::Neg(tau), 1.0f), eps),
                         tensor::Mul(tau, target));
  Context ctx = Encode(b);
  GpmForward f;
  f.v_star = tensor::Sub(target, eps).Detach();
  f.v_hat = Velocity(ctx, x.Detach(), b.tau);
  f.c_hat = ctx.c_hat;
  f.object_hat = ctx.object_hat;
  return f;
}

// Mirrors nn::PerceiverBlock (one cross-attention, its MLP, then TransformerBlocks) and
// nn::TransformerBlock op by op, so that PlannedVelocity computes what Velocity computes
// in the same order; the parameters are found by the names those layers register.
struct GpmModel::ExpertPlan {
  struct Lin {
    Tensor w, b;
  };
  struct Norm {
    Tensor g, b;
  };
  struct SelfBlock {
    Norm ln1, ln2;
    Lin qkv, out, fc1, fc2;
  };
  struct Block {
    Norm ln_q, ln_mlp;
    Lin q, out, fc1, fc2;
    Tensor kv;  // [n, S, 2E]: Linear_kv(LN_kv(H_pol)), constant over the integration
    std::vector<SelfBlock> self;
  };
  Lin in, time1, time2, out;
  Tensor step_pos;
  Norm out_norm;
  std::vector<Block> blocks;
  Tensor keep;  // [n, 1, S] the context keep-mask
};

namespace {

// Detached views: the plan's ops never record gradients for parameters, so a guided
// step's backward pass computes the gradient with respect to X alone.
Tensor Param(const nn::ParameterArena& arena, const std::string& name) {
  const nn::ParamId id = arena.Find(name);
  WLA3_CHECK_GE(id, 0) << "GPM expert parameter " << name << " is missing";
  return arena.View(id).Detach();
}

}  // namespace

GpmModel::ExpertPlan GpmModel::PlanExpert(const Context& ctx) const {
  const nn::ParameterArena& a = *arena_;
  auto lin = [&](const std::string& p) {
    return ExpertPlan::Lin{Param(a, p + ".weight"), Param(a, p + ".bias")};
  };
  auto norm = [&](const std::string& p) {
    return ExpertPlan::Norm{Param(a, p + ".weight"), Param(a, p + ".bias")};
  };
  ExpertPlan plan;
  plan.in = lin("gpm.expert.in");
  plan.time1 = lin("gpm.expert.time.fc1");
  plan.time2 = lin("gpm.expert.time.fc2");
  plan.out = lin("gpm.expert.out");
  plan.out_norm = norm("gpm.expert.out_norm");
  plan.step_pos = Param(a, "gpm.expert.step_pos");
  plan.keep = ctx.keep;
  for (int i = 0; i < options_.expert_layers; ++i) {
    const std::string p = "gpm.expert.blocks." + std::to_string(i);
    ExpertPlan::Block blk;
    blk.ln_q = norm(p + ".ln_q");
    blk.ln_mlp = norm(p + ".ln_mlp");
    blk.q = lin(p + ".cross.q");
    blk.out = lin(p + ".cross.out");
    blk.fc1 = lin(p + ".mlp.fc1");
    blk.fc2 = lin(p + ".mlp.fc2");
    const ExpertPlan::Norm ln_kv = norm(p + ".ln_kv");
    const ExpertPlan::Lin kv = lin(p + ".cross.kv");
    blk.kv = tensor::Linear(tensor::LayerNorm(ctx.tokens, ln_kv.g, ln_kv.b), kv.w, kv.b);
    for (int j = 0; a.Find(p + ".self." + std::to_string(j) + ".ln1.weight") >= 0; ++j) {
      const std::string sp = p + ".self." + std::to_string(j);
      blk.self.push_back({norm(sp + ".ln1"), norm(sp + ".ln2"), lin(sp + ".attn.qkv"),
                          lin(sp + ".attn.out"), lin(sp + ".mlp.fc1"), lin(sp + ".mlp.fc2")});
    }
    plan.blocks.push_back(std::move(blk));
  }
  return plan;
}

Tensor GpmModel::PlannedVelocity(const ExpertPlan& plan, const Tensor& x, float tau) const {
  using tensor::Add;
  using tensor::LayerNorm;
  using tensor::Linear;
  using tensor::LinearGelu;
  const int64_t n = x.dim(0), E = options_.expert_dim;
  const int heads = options_.num_heads;
  Tensor t = Tensor::Full({n}, tau);
  Tensor temb = Linear(LinearGelu(nn::SinusoidalTimeEmbedding(t, E), plan.time1.w, plan.time1.b),
                       plan.time2.w, plan.time2.b);
  Tensor q =
      Add(Add(Linear(x, plan.in.w, plan.in.b), plan.step_pos), tensor::Reshape(temb, {n, 1, E}));
  const tensor::AttentionMask cross_mask{plan.keep, false};
  for (const ExpertPlan::Block& blk : plan.blocks) {
    Tensor h = Add(q, Linear(tensor::CrossAttentionPacked(
                                 Linear(LayerNorm(q, blk.ln_q.g, blk.ln_q.b), blk.q.w, blk.q.b),
                                 blk.kv, heads, cross_mask),
                             blk.out.w, blk.out.b));
    h = Add(h, Linear(LinearGelu(LayerNorm(h, blk.ln_mlp.g, blk.ln_mlp.b), blk.fc1.w, blk.fc1.b),
                      blk.fc2.w, blk.fc2.b));
    for (const ExpertPlan::SelfBlock& sb : blk.self) {
      Tensor g = Add(
          h, Linear(tensor::SelfAttentionPacked(
                        Linear(LayerNorm(h, sb.ln1.g, sb.ln1.b), sb.qkv.w, sb.qkv.b), heads, {}),
                    sb.out.w, sb.out.b));
      h = Add(g, Linear(LinearGelu(LayerNorm(g, sb.ln2.g, sb.ln2.b), sb.fc1.w, sb.fc1.b), sb.fc2.w,
                        sb.fc2.b));
    }
    q = h;
  }
  return Linear(LayerNorm(q, plan.out_norm.g, plan.out_norm.b), plan.out.w, plan.out.b);
}

Tensor GpmModel::Sample(const GpmBatch& b, int steps, const SampleGuide* guide) const {
  WLA3_CHECK_GE(steps, 1);
  const int64_t n = b.n, Wc = options_.chunk_width();
  const size_t numel = static_cast<size_t>(n * kChunkSteps * Wc);
  if (guide != nullptr) {
    WLA3_CHECK(guide->target.size() == numel && guide->weight.size() == numel)
        << "SampleGuide holds " << guide->target.size() << " targets and " << guide->weight.size()
        << " weights for " << numel << " chunk values";
    WLA3_CHECK_GT(guide->max_guidance, 0.0f);
  }
  Context ctx;
  std::optional<ExpertPlan> plan;
  {
    tensor::NoGradGuard no_grad;
    ctx = Encode(b);
    plan.emplace(PlanExpert(ctx));
  }
  Tensor x = Tensor::FromVector({n, kChunkSteps, Wc}, b.noise);
  const float dt = 1.0f / static_cast<float>(steps);
  for (int i = 0; i < steps; ++i) {
    const float tau = static_cast<float>(i) * dt;
    if (guide == nullptr) {
      tensor::NoGradGuard no_grad;
      x = tensor::Add(x, tensor::Scale(PlannedVelocity(*plan, x, tau), dt));
      continue;
    }
    // Guided step: v and the vector-Jacobian product (Y - X1_hat)^T M dX1_hat/dX from one
    // recorded forward pass and one backward pass on a tape local to this step.
    tensor::Tape tape;
    Tensor leaf = x.Clone();
    leaf.set_requires_grad(true);
    Tensor v = PlannedVelocity(*plan, leaf, tau);
    Tensor x1 = tensor::Add(leaf, tensor::Scale(v, 1.0f - tau));
    std::vector<float> residual(numel);
    const float* px1 = x1.data();
    for (size_t k = 0; k < numel; ++k) residual[k] = guide->weight[k] * (guide->target[k] - px1[k]);
    tape.Backward(x1, residual);
    // gain = min(beta, (1 - tau) / (tau r^2)), r^2 = (1 - tau)^2 / (tau^2 + (1 - tau)^2);
    // it grows without bound as tau -> 0, where the clip takes over.
    const double tt = tau, u = 1.0 - tt;
    const double gain = tt <= 0.0
                            ? guide->max_guidance
                            : std::min<double>(guide->max_guidance, (tt * tt + u * u) / (tt * u));
    const float* pv = v.data();
    const float* pg = leaf.grad();
    Tensor next = Tensor::Empty({n, kChunkSteps, Wc});
    float* pn = next.data();
    const float* px = x.data();
    for (size_t k = 0; k < numel; ++k) {
      const double corr = pg != nullptr ? gain * static_cast<double>(pg[k]) : 0.0;
      pn[k] = px[k] + dt * static_cast<float>(static_cast<double>(pv[k]) + corr);
    }
    x = next;
  }
  return x;
}

Tensor GpmModel::LocateObject(const GpmBatch& b) const {
  WLA3_CHECK(options_.locate_object) << "LocateObject needs locate_object";
  tensor::NoGradGuard no_grad;
  return Encode(b).object_hat;
}

Tensor GpmModel::SampleReference(const GpmBatch& b, int steps) const {
  WLA3_CHECK_GE(steps, 1);
  tensor::NoGradGuard no_grad;
  const int64_t n = b.n, Wc = options_.chunk_width();
  Context ctx = Encode(b);
  Tensor x = Tensor::FromVector({n, kChunkSteps, Wc}, b.noise).Clone();
  const float dt = 1.0f / static_cast<float>(steps);
  std::vector<float> tau(static_cast<size_t>(n));
  for (int i = 0; i < steps; ++i) {
    std::fill(tau.begin(), tau.end(), static_cast<float>(i) * dt);
    x = tensor::Add(x, tensor::Scale(Velocity(ctx, x, tau), dt));
  }
  return x;
}

GpmLossSums GpmLosses(const GpmOptions& o, const GpmBatch& b, const GpmForward& f) {
  const int64_t n = b.n;
  GpmLossSums l;
  Tensor rob_hat = f.v_hat, rob_star = f.v_star;
  if (o.HasLatentBranch()) {
    Tensor mask = Tensor::FromVector({n, kChunkSteps, 1}, b.latent_mask);
    Tensor hat = tensor::Slice(f.v_hat, 2, 0, kLatentDim);
    Tensor star = tensor::Slice(f.v_star, 2, 0, kLatentDim);
    l.branch[kBranchLatent].numerator = tensor::MaskedSquaredErrorSum(hat, star, mask);
    l.branch[kBranchLatent].count = tensor::MaskCount(mask, hat.shape());
    rob_hat = tensor::Slice(f.v_hat, 2, kLatentDim, kActionDim);
    rob_star = tensor::Slice(f.v_star, 2, kLatentDim, kActionDim);
  }
  Tensor rob_mask = Tensor::FromVector({n, kChunkSteps, kActionDim}, b.action_mask);
  l.branch[kBranchRobot].numerator = tensor::MaskedSquaredErrorSum(rob_hat, rob_star, rob_mask);
  l.branch[kBranchRobot].count = tensor::MaskCount(rob_mask, rob_hat.shape());
  if (o.HasSemantic()) {
    Tensor mask = Tensor::FromVector({n, 1}, b.sla_mask);
    Tensor c = Tensor::FromVector({n, o.sla_dim}, b.c_seg);
    l.branch[kBranchSemantic].numerator = tensor::MaskedSquaredErrorSum(f.c_hat, c, mask);
    l.branch[kBranchSemantic].count = tensor::MaskCount(mask, {n, 1});
  }
  if (o.locate_object) {
    Tensor mask = Tensor::FromVector({n, 1}, b.object_mask);
    Tensor target = Tensor::FromVector({n, 3}, b.object_position);
    l.branch[kBranchObject].numerator = tensor::MaskedSquaredErrorSum(f.object_hat, target, mask);
    l.branch[kBranchObject].count = tensor::MaskCount(mask, {n, 3});
  }
  return l;
}

}  // namespace wla3::models::gpm
