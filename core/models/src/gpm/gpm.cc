#include "wla3/models/gpm/gpm.h"

#include <cmath>
#include <sstream>

#include "wla3/common/check.h"
#include "wla3/models/gpm/tokenizer.h"

namespace wla3::models::gpm {

using tensor::Shape;

int CameraSlot(const std::string& camera) {
  for (int s = 0; s < kNumCameraSlots; ++s) {
    if (camera == kCameraSlotNames[s]) return s;
  }
  return -1;
}

int EmbodimentIndex(const std::string& e) {
  if (e == "agibot_g1") return 0;
  if (e == "human_hand") return 1;
  if (e == "umi_gripper") return 2;
  return -1;
}

int NativeActionDim(const std::string& e) {
  switch (EmbodimentIndex(e)) {
    case 0:
      return 16;
    case 1:
      return 0;
    case 2:
      return 8;
  }
  return -1;
}

int NativeStateDim(const std::string& e) { return NativeActionDim(e); }

std::string VariantName(Variant v) {
  switch (v) {
    case Variant::kBaseline:
      return "baseline";
    case Variant::kLacwm:
      return "lacwm";
    case Variant::kLara:
      return "lara";
    case Variant::kFull:
      return "full";
  }
  return "?";
}

Expected<Variant> ParseVariant(const std::string& name) {
  for (Variant v : {Variant::kBaseline, Variant::kLacwm, Variant::kLara, Variant::kFull}) {
    if (VariantName(v) == name) return v;
  }
  return Status::InvalidArgument("gpm variant '" + name +
                                 "': expected baseline, lacwm, lara or full");
}

std::string PhaseName(Phase p) { return p == Phase::kMid ? "gpm_mid" : "gpm_post"; }

int64_t GpmOptions::vocabulary_size() const {
  Expected<Tokenizer> t = Tokenizer::Parse(vocabulary);
  return t.ok() ? t->size() : 2;
}

Expected<GpmOptions> GpmOptions::Preset(const std::string& name) {
  GpmOptions o;
  WLA3_ASSIGN_OR_RETURN(o.world_model, lacwm::LacwmOptions::Preset(name));
  if (name == "tiny") return o;
  o.dim = 128;
  o.expert_dim = 128;
  o.vlm_layers = 4;
  o.expert_layers = 3;
  return o;
}

Status GpmOptions::Validate() const {
  auto fail = [](const std::string& m) { return Status::InvalidArgument("gpm options: " + m); };
  if (image_size < 1 || patch < 1 || image_size % patch != 0) {
    return fail("image_size must be a positive multiple of patch");
  }
  if (dim < 1 || num_heads < 1 || dim % num_heads != 0) return fail("dim % num_heads != 0");
  if (expert_dim < 1 || expert_dim % num_heads != 0) return fail("expert_dim % num_heads != 0");
  if (vlm_layers < 1 || expert_layers < 1) return fail("layers must be >= 1");
  if (max_words < 1) return fail("max_words must be >= 1");
  if (sla_dim < 1) return fail("sla_dim must be >= 1");
  if (!Tokenizer::Parse(vocabulary).ok()) return fail("vocabulary does not parse");
  if (HasWorldModel()) {
    WLA3_RETURN_IF_ERROR(world_model.Validate());
    if (world_model.vocabulary != vocabulary) {
      return fail("the world model's vocabulary differs from the policy's");
    }
  }
  return Status::Ok();
}

std::string GpmOptions::ConfigString() const {
  std::ostringstream s;
  s << PhaseName(phase) << " variant=" << VariantName(variant) << " image_size=" << image_size
    << " patch=" << patch << " dim=" << dim << " num_heads=" << num_heads
    << " vlm_layers=" << vlm_layers << " max_words=" << max_words << " sla_dim=" << sla_dim
    << " expert_dim=" << expert_dim << " expert_layers=" << expert_layers
    << " vocabulary=" << vocabulary;
  if (HasWorldModel()) s << " || " << world_model.ConfigString();
  return s.str();
}

Expected<GpmOptions> GpmOptions::FromConfigString(const std::string& config) {
  const size_t bar = config.find(" || ");
  std::istringstream in(config.substr(0, bar));
  std::string kind;
  in >> kind;
  GpmOptions o;
  if (kind == "gpm_mid") {
    o.phase = Phase::kMid;
  } else if (kind == "gpm_post") {
    o.phase = Phase::kPost;
  } else {
    return Status::FailedPrecondition("a '" + kind + "' model, not gpm_mid or gpm_post");
  }
  std::string kv;
  while (in >> kv) {
    const size_t eq = kv.find('=');
    if (eq == std::string::npos) return Status::InvalidArgument("gpm config: bad item " + kv);
    const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    try {
      if (k == "variant") {
        WLA3_ASSIGN_OR_RETURN(o.variant, ParseVariant(v));
      } else if (k == "image_size")
        o.image_size = std::stoll(v);
      else if (k == "patch")
        o.patch = std::stoll(v);
      else if (k == "dim")
        o.dim = std::stoll(v);
      else if (k == "num_heads")
        o.num_heads = std::stoi(v);
      else if (k == "vlm_layers")
        o.vlm_layers = std::stoi(v);
      else if (k == "max_words")
        o.max_words = std::stoi(v);
      else if (k == "sla_dim")
        o.sla_dim = std::stoll(v);
      else if (k == "expert_dim")
        o.expert_dim = std::stoll(v);
      else if (k == "expert_layers")
        o.expert_layers = std::stoi(v);
      else if (k == "vocabulary")
        o.vocabulary = v;
      else
        return Status::InvalidArgument("gpm config: unknown key " + k);
    } catch (const std::exception&) {
      return Status::InvalidArgument("gpm config: bad value in " + kv);
    }
  }
  if (o.HasWorldModel()) {
    if (bar == std::string::npos) {
      return Status::InvalidArgument("gpm config: variant " + VariantName(o.variant) +
                                     " needs a world-model config");
    }
    WLA3_ASSIGN_OR_RETURN(o.world_model,
                          lacwm::LacwmOptions::FromConfigString(config.substr(bar + 4)));
  }
  WLA3_RETURN_IF_ERROR(o.Validate());
  return o;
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

GpmModel::Context GpmModel::Encode(const GpmBatch& b) const {
  const GpmOptions& o = options_;
  const int64_t n = b.n, S = o.image_size, P = o.patches(), W = o.max_words, D = o.dim;
  std::vector<Tensor> parts;
  std::vector<float> keep;
  const bool sem = o.HasSemantic();
  const int64_t L = kNumCameraSlots * P + W + (sem ? 1 : 0);
  keep.assign(static_cast<size_t>(n * L), 0.0f);
  for (int s = 0; s < kNumCameraSlots; ++s) {
    parts.push_back(patch_[s].Forward(Tensor::FromVector({n, 3, S, S}, b.images[s])));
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
    }
    for (int64_t j = 0; j < W; ++j) {
      k[kNumCameraSlots * P + j] = b.words[static_cast<size_t>(i * W + j)] != Tokenizer::kPadId;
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
  return f;
}

Tensor GpmModel::Sample(const GpmBatch& b, int steps) const {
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
  return l;
}

}  // namespace wla3::models::gpm
