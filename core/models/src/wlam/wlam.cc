#include "wla3/models/wlam/wlam.h"

#include <cmath>
#include <sstream>

#include "wla3/common/check.h"

namespace wla3::models::wlam {

using tensor::Shape;

std::string InputVariantName(InputVariant v) {
  switch (v) {
    case InputVariant::kPrimary:
      return "primary";
    case InputVariant::kCameras:
      return "cameras";
    case InputVariant::kFull:
      return "full";
  }
  return "full";
}

Expected<InputVariant> ParseInputVariant(const std::string& name) {
  if (name == "primary") return InputVariant::kPrimary;
  if (name == "cameras") return InputVariant::kCameras;
  if (name == "full") return InputVariant::kFull;
  return Status::InvalidArgument("WLAM inputs '" + name + "': expected primary, cameras or full");
}

Expected<WlamOptions> WlamOptions::Preset(const std::string& name) {
  WlamOptions o;
  if (name == "tiny") {
    o.dim = 64, o.num_heads = 4, o.encoder_layers = 2, o.decoder_layers = 2;
  } else if (name == "small") {
    o.dim = 256, o.num_heads = 8, o.encoder_layers = 3, o.decoder_layers = 2;
  } else if (name == "paper") {
    o.image_size = 64, o.dim = 1024, o.num_heads = 16, o.encoder_layers = 12, o.decoder_layers = 4;
  } else {
    return Status::InvalidArgument("WLAM preset '" + name + "': expected tiny, small or paper");
  }
  return o;
}

Status WlamOptions::Validate() const {
  auto fail = [](const std::string& rule) {
    return Status::InvalidArgument("Violated constraint: WlamOptions::" + rule);
  };
  if (patch < 1) return fail("patch >= 1");
  if (image_size < patch || image_size % patch != 0) return fail("image_size % patch == 0");
  if (image_size % kFrameChangeCell != 0) return fail("image_size % kFrameChangeCell == 0");
  if (num_heads < 1 || dim < num_heads || dim % num_heads != 0) return fail("dim % num_heads == 0");
  if (encoder_layers < 1) return fail("encoder_layers >= 1");
  if (decoder_layers < 1) return fail("decoder_layers >= 1");
  if (mlp_ratio < 1) return fail("mlp_ratio >= 1");
  if (max_offset < 1) return fail("max_offset >= 1");
  return Status::Ok();
}

std::string WlamOptions::ConfigString() const {
  std::ostringstream s;
  s << "wlam.v1 image_size=" << image_size << " patch=" << patch << " dim=" << dim
    << " num_heads=" << num_heads << " encoder_layers=" << encoder_layers
    << " decoder_layers=" << decoder_layers << " mlp_ratio=" << mlp_ratio
    << " inputs=" << InputVariantName(inputs);
  // Named only when there is more than the one row a checkpoint of before had, so such a
  // config is still the same string.
  if (max_offset != 1) s << " max_offset=" << max_offset;
  return s.str();
}

Expected<WlamOptions> WlamOptions::FromConfigString(const std::string& config) {
  std::istringstream in(config);
  std::string word;
  in >> word;
  if (word != "wlam.v1") return Status::InvalidArgument("not a WLAM config: '" + config + "'");
  WlamOptions o;
  while (in >> word) {
    const size_t eq = word.find('=');
    if (eq == std::string::npos) return Status::InvalidArgument("WLAM config: bad item " + word);
    const std::string key = word.substr(0, eq), value = word.substr(eq + 1);
    if (key == "inputs") {
      WLA3_ASSIGN_OR_RETURN(o.inputs, ParseInputVariant(value));
      continue;
    }
    const int64_t v = std::stoll(value);
    if (key == "image_size")
      o.image_size = v;
    else if (key == "patch")
      o.patch = v;
    else if (key == "dim")
      o.dim = v;
    else if (key == "num_heads")
      o.num_heads = static_cast<int>(v);
    else if (key == "encoder_layers")
      o.encoder_layers = static_cast<int>(v);
    else if (key == "decoder_layers")
      o.decoder_layers = static_cast<int>(v);
    else if (key == "mlp_ratio")
      o.mlp_ratio = v;
    else if (key == "max_offset")
      o.max_offset = static_cast<int>(v);
    else
      return Status::InvalidArgument("WLAM config: unknown key " + key);
  }
  WLA3_RETURN_IF_ERROR(o.Validate());
  return o;
}

std::vector<float> PooledFrameChange(const std::vector<float>& image0,
                                     const std::vector<float>& image1, int64_t n,
                                     int64_t image_size) {
  const int64_t hw = image_size, cells = hw / kFrameChangeCell;
  WLA3_CHECK(hw % kFrameChangeCell == 0) << "frames of " << hw << " px";
  WLA3_CHECK(static_cast<int64_t>(image0.size()) == n * 3 * hw * hw &&
             image1.size() == image0.size())
      << "frames do not match [n, 3, H, W]";
  const float scale = kFrameChangeGain / static_cast<float>(kFrameChangeCell * kFrameChangeCell);
  std::vector<float> out(static_cast<size_t>(n * 6 * cells * cells), 0.0f);
  for (int64_t i = 0; i < n; ++i)
    for (int64_t c = 0; c < 3; ++c)
      for (int64_t y = 0; y < hw; ++y)
        for (int64_t x = 0; x < hw; ++x) {
          const size_t src = static_cast<size_t>(((i * 3 + c) * hw + y) * hw + x);
          const float d = (image1[src] - image0[src]) * scale;
          const int64_t cell = (y / kFrameChangeCell) * cells + x / kFrameChangeCell;
          out[static_cast<size_t>((i * 6 + c) * cells * cells + cell)] += d;
          out[static_cast<size_t>((i * 6 + 3 + c) * cells * cells + cell)] += std::fabs(d);
        }
  return out;
}

int64_t WlamOptions::change_token_inputs() const {
  const int64_t cells = image_size / kFrameChangeCell;
  return 6 * cells * cells;
}

TransitionBatch::TransitionBatch(const WlamOptions& options, int64_t batch_size)
    : n(batch_size), image_size(options.image_size) {
  const size_t hw = static_cast<size_t>(image_size * image_size);
  const size_t nn = static_cast<size_t>(n);
  for (int s = 0; s < kNumCameraSlots; ++s) {
    image0[s].assign(nn * 3 * hw, 0.0f);
    image1[s].assign(nn * 3 * hw, 0.0f);
    depth1[s].assign(nn * hw, 0.0f);
    flow[s].assign(nn * 2 * hw, 0.0f);
    flow_patch[s].assign(nn * static_cast<size_t>(options.patches_per_camera()) * 2, 0.0f);
    camera_recorded[s].assign(nn, 0.0f);
    depth_recorded[s].assign(nn, 0.0f);
    flow_recorded[s].assign(nn, 0.0f);
    camera_input[s].assign(nn, 0.0f);
  }
  state0.assign(nn * kStateDim, 0.0f);
  state1.assign(nn * kStateDim, 0.0f);
  state_change.assign(nn * kStateDim, 0.0f);
  state_dims.assign(nn * kStateDim, 0.0f);
  state_recorded.assign(nn, 0.0f);
  state_input.assign(nn, 0.0f);
  profile.assign(nn, 0);
  noise.assign(nn * kLatentDim, 0.0f);
}

void TransitionBatch::InputAllRecorded(const WlamOptions& options) {
  for (int s = 0; s < kNumCameraSlots; ++s)
    for (int64_t i = 0; i < n; ++i)
      camera_input[s][i] = options.CameraUsed(s) ? camera_recorded[s][i] : 0.0f;
  for (int64_t i = 0; i < n; ++i) state_input[i] = options.StateUsed() ? state_recorded[i] : 0.0f;
}

Tensor TransitionBatch::NoiseTensor() const { return Tensor::FromVector({n, kLatentDim}, noise); }

WlamModel::WlamModel(nn::ParameterArena& arena, const WlamOptions& options)
    : options_(options), arena_(&arena) {
  WLA3_CHECK(options.Validate().ok()) << options.Validate().ToString();
  const int64_t d = options.dim;
  state_mean_ = arena.Add("wlam.norm.state_mean", {kStateDim}, nn::Init::Zeros(), false);
  state_std_ = arena.Add("wlam.norm.state_std", {kStateDim}, nn::Init::Ones(), false);
  // One flat row of kStateDim per offset: with one offset the layout of the checkpoints
  // written before offsets were sampled.
  state_change_std_ = arena.Add("wlam.norm.state_change_std", {options.max_offset * kStateDim},
                                nn::Init::Ones(), false);
  flow_patch_rms_ =
      arena.Add("wlam.norm.flow_patch_rms", {kNumFlowPatchStats}, nn::Init::Ones(), false);
  arena.SetFrozen("wlam.norm.");
  const nn::Init token_init = nn::Init::Normal(0.0f, 0.02f);
  cls_ = arena.Add("wlam.enc.cls", {1, d}, token_init, false);
  enc_profile_ = arena.Add("wlam.enc.profile", {kNumEmbodiments, d}, token_init, false);
  endpoint_ = arena.Add("wlam.enc.endpoint", {2, d}, token_init, false);
  nn::PatchEmbedOptions pe;
  pe.channels = 3, pe.height = pe.width = options.image_size, pe.patch = options.patch, pe.dim = d;
  for (int s = 0; s < kNumCameraSlots; ++s) {
    enc_patch_[s] = nn::PatchEmbed(arena, std::string("wlam.enc.patch.") + kCameraSlotNames[s], pe);
    enc_patch_change_[s] =
        nn::PatchEmbed(arena, std::string("wlam.enc.patch_change.") + kCameraSlotNames[s], pe);
    dec_patch_[s] = nn::PatchEmbed(arena, std::string("wlam.dec.patch.") + kCameraSlotNames[s], pe);
  }
  for (int s = 0; s < kNumCameraSlots; ++s)
    enc_change_token_[s] =
        nn::Linear(arena, std::string("wlam.enc.change_token.") + kCameraSlotNames[s],
                   options.change_token_inputs(), d);
  enc_state_ = nn::Linear(arena, "wlam.enc.state", 2 * kStateDim, d);
  enc_state_change_ = nn::Linear(arena, "wlam.enc.state_change", 2 * kStateDim, d);
  nn::TransformerBlockOptions bo;
  bo.dim = d, bo.num_heads = options.num_heads, bo.mlp_ratio = options.mlp_ratio;
  for (int l = 0; l < options.encoder_layers; ++l)
    enc_blocks_.emplace_back(arena, "wlam.enc.blocks." + std::to_string(l), bo);
  enc_norm_ = nn::LayerNorm(arena, "wlam.enc.norm", d);
  mu_head_ = nn::Linear(arena, "wlam.enc.mu", d, kLatentDim);
  log_sigma_head_ = nn::Linear(arena, "wlam.enc.log_sigma", d, kLatentDim);

  dec_profile_ = arena.Add("wlam.dec.profile", {kNumEmbodiments, d}, token_init, false);
  dec_state_ = nn::Linear(arena, "wlam.dec.state", 2 * kStateDim, d);
  z_token_ = nn::Linear(arena, "wlam.dec.z_token", kLatentDim, d);
  z_shift_ = nn::Linear(arena, "wlam.dec.z_shift", kLatentDim, d);
  for (int l = 0; l < options.decoder_layers; ++l)
    dec_blocks_.emplace_back(arena, "wlam.dec.blocks." + std::to_string(l), bo);
  dec_norm_ = nn::LayerNorm(arena, "wlam.dec.norm", d);
  const int64_t pp = options.patch * options.patch;
  pixel_head_ = nn::Linear(arena, "wlam.dec.pixel", d, 3 * pp);
  flow_head_ = nn::Linear(arena, "wlam.dec.flow", d, 2 * pp);
  depth_head_ = nn::Linear(arena, "wlam.dec.depth", d, pp);
  state_head_ = nn::Linear(arena, "wlam.dec.state_out", d, kStateDim);
  flow_patch_head_ = nn::Linear(arena, "wlam.dec.flow_patch", d, 2);
}

const float* WlamModel::state_mean() const {
  return arena_->data() + arena_->info(state_mean_).offset;
}
const float* WlamModel::state_std() const {
  return arena_->data() + arena_->info(state_std_).offset;
}
const float* WlamModel::state_change_std(int h) const {
  WLA3_CHECK(h >= 1 && h <= options_.max_offset)
      << "state change statistics of offset " << h << ", kept for 1.." << options_.max_offset;
  return arena_->data() + arena_->info(state_change_std_).offset + (h - 1) * kStateDim;
}
void WlamModel::SetStateChangeStatistics(int h, const float* change_std) {
  WLA3_CHECK(h >= 1 && h <= options_.max_offset)
      << "state change statistics of offset " << h << ", kept for 1.." << options_.max_offset;
  float* s = arena_->data() + arena_->info(state_change_std_).offset + (h - 1) * kStateDim;
  for (int i = 0; i < kStateDim; ++i) {
    WLA3_CHECK(change_std[i] > 0.0f)
        << "state change std of dim " << i << " at offset " << h << " is " << change_std[i];
    s[i] = change_std[i];
  }
}
const float* WlamModel::flow_patch_rms() const {
  return arena_->data() + arena_->info(flow_patch_rms_).offset;
}
void WlamModel::SetFlowPatchStatistics(const float* rms) {
  float* r = arena_->data() + arena_->info(flow_patch_rms_).offset;
  for (int i = 0; i < kNumFlowPatchStats; ++i) {
    WLA3_CHECK(rms[i] > 0.0f) << "patch flow rms " << i << " is " << rms[i];
    r[i] = rms[i];
  }
}
void WlamModel::SetStateStatistics(const float* mean, const float* std) {
  float* m = arena_->data() + arena_->info(state_mean_).offset;
  float* s = arena_->data() + arena_->info(state_std_).offset;
  for (int i = 0; i < kStateDim; ++i) {
    WLA3_CHECK(std[i] > 0.0f) << "state std of dim " << i << " is " << std[i];
    m[i] = mean[i];
    s[i] = std[i];
  }
}

Tensor WlamModel::Images(const std::vector<float>& data, int64_t n) const {
  return Tensor::FromVector({n, 3, options_.image_size, options_.image_size}, data);
}

Tensor WlamModel::ProfileTokens(const nn::ParamId table,
                                const std::vector<int64_t>& profile) const {
  const int64_t n = static_cast<int64_t>(profile.size());
  return tensor::Reshape(tensor::IndexSelect(arena_->View(table), 0, profile),
                         {n, 1, options_.dim});
}

Tensor WlamModel::StateToken(const nn::Linear& proj, const std::vector<float>& state,
                             const std::vector<float>& dims, int64_t n) const {
  // The validity mask is an input too, so that a zero-padded dim is told apart from a
  // recorded zero.
  Tensor x = tensor::Concat(
      {Tensor::FromVector({n, kStateDim}, state), Tensor::FromVector({n, kStateDim}, dims)}, 1);
  return tensor::Reshape(proj.Forward(x), {n, 1, options_.dim});
}

namespace {

// Tokens and their per-sample keep values, assembled group by group.
struct TokenSequence {
  std::vector<Tensor> groups;
  std::vector<std::vector<float>> keep;  // per group: [n]
  std::vector<int64_t> lengths;
  int64_t length = 0;

  int64_t Push(Tensor tokens, std::vector<float> sample_keep) {
    const int64_t offset = length;
    lengths.push_back(tokens.dim(1));
    length += tokens.dim(1);
    groups.push_back(std::move(tokens));
    keep.push_back(std::move(sample_keep));
    return offset;
  }
  Tensor KeepMask(int64_t n) const {
    std::vector<float> m(static_cast<size_t>(n * length));
    for (int64_t i = 0; i < n; ++i) {
      int64_t col = 0;
      for (size_t g = 0; g < groups.size(); ++g)
        for (int64_t j = 0; j < lengths[g]; ++j) m[i * length + col++] = keep[g][i];
    }
    return Tensor::FromVector({n, 1, length}, m);
  }
};

bool AnyNonZero(const std::vector<float>& v) {
  for (float x : v)
    if (x != 0.0f) return true;
  return false;
}

}  // namespace

EncoderOutput WlamModel::Encode(const TransitionBatch& b) const {
  const int64_t n = b.n, d = options_.dim;
  WLA3_CHECK(b.image_size == options_.image_size) << "batch frames do not match the model";
  const Tensor endpoint = arena_->View(endpoint_);
  const Tensor e0 = tensor::Slice(endpoint, 0, 0, 1), e1 = tensor::Slice(endpoint, 0, 1, 1);
  TokenSequence seq;
  std::vector<float> ones(static_cast<size_t>(n), 1.0f);
  seq.Push(tensor::Reshape(tensor::IndexSelect(arena_->View(cls_), 0,
                                               std::vector<int64_t>(static_cast<size_t>(n), 0)),
                           {n, 1, d}),
           ones);
  seq.Push(ProfileTokens(enc_profile_, b.profile), ones);
  std::vector<float> state_keep(static_cast<size_t>(n), 0.0f);
  for (int64_t i = 0; i < n; ++i)
    state_keep[i] = options_.StateUsed() ? b.state_input[i] * b.state_recorded[i] : 0.0f;
  if (AnyNonZero(state_keep)) {
    seq.Push(tensor::Add(StateToken(enc_state_, b.state0, b.state_dims, n), e0), state_keep);
    // The t+h token also carries the change itself. In units of the state's spread a
    // one-step change is ~1e-2 of the values either token holds; left for attention to
    // subtract after layer norm, it is lost, and the latent with it.
    Tensor t1 = tensor::Add(StateToken(enc_state_, b.state1, b.state_dims, n),
                            StateToken(enc_state_change_, b.state_change, b.state_dims, n));
    seq.Push(tensor::Add(t1, e1), state_keep);
  }
  for (int s = 0; s < kNumCameraSlots; ++s) {
    if (!options_.CameraUsed(s)) continue;
    std::vector<float> keep(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) keep[i] = b.camera_input[s][i] * b.camera_recorded[s][i];
    // A slot no transition of the batch shows adds only blocked tokens; skipping it
    // leaves every output unchanged.
    if (!AnyNonZero(keep)) continue;
    seq.Push(tensor::Add(enc_patch_[s].Forward(Images(b.image0[s], n)), e0), keep);
    // Likewise the frame difference: one-step changes are a few intensity levels in a
    // few patches, so it is amplified (kFrameChangeGain) into the range of a frame.
    const Tensor x0 = Images(b.image0[s], n), x1 = Images(b.image1[s], n);
    Tensor change =
        enc_patch_change_[s].Forward(tensor::Scale(tensor::Sub(x1, x0), kFrameChangeGain));
    seq.Push(tensor::Add(tensor::Add(enc_patch_[s].Forward(x1), change), e1), keep);
    // The whole frame's coarse change as one token: a hand moves in one or two patches,
    // and [CLS] would first have to learn where to attend before the latent could carry
    // the motion (docs/wlam.md, "The frame-change token").
    Tensor pooled =
        Tensor::FromVector({n, options_.change_token_inputs()},
                           PooledFrameChange(b.image0[s], b.image1[s], n, options_.image_size));
    seq.Push(tensor::Add(tensor::Reshape(enc_change_token_[s].Forward(pooled), {n, 1, d}), e1),
             keep);
  }
  Tensor x = tensor::Concat(seq.groups, 1);
  const tensor::AttentionMask mask{seq.KeepMask(n), false};
  for (const auto& block : enc_blocks_) x = block.Forward(x, mask);
  x = enc_norm_.Forward(x);
  EncoderOutput out;
  out.g = tensor::Reshape(tensor::Slice(x, 1, 0, 1), {n, d});
  out.mu = mu_head_.Forward(out.g);
  out.log_sigma = log_sigma_head_.Forward(out.g);
  return out;
}

DecoderOutput WlamModel::Decode(const TransitionBatch& b, const Tensor& z) const {
  const int64_t n = b.n, d = options_.dim;
  WLA3_CHECK(z.rank() == 2 && z.dim(0) == n && z.dim(1) == kLatentDim) << "z must be [n, 32]";
  TokenSequence seq;
  std::vector<float> ones(static_cast<size_t>(n), 1.0f);
  seq.Push(tensor::Reshape(z_token_.Forward(z), {n, 1, d}), ones);
  seq.Push(ProfileTokens(dec_profile_, b.profile), ones);
  int64_t state_offset = -1;
  std::vector<float> state_keep(static_cast<size_t>(n), 0.0f);
  for (int64_t i = 0; i < n; ++i) state_keep[i] = options_.StateUsed() ? b.state_recorded[i] : 0.0f;
  if (AnyNonZero(state_keep))
    state_offset = seq.Push(StateToken(dec_state_, b.state0, b.state_dims, n), state_keep);
  std::array<int64_t, kNumCameraSlots> camera_offset;
  camera_offset.fill(-1);
  for (int s = 0; s < kNumCameraSlots; ++s) {
    if (!options_.CameraUsed(s) || !AnyNonZero(b.camera_recorded[s])) continue;
    camera_offset[s] =
        seq.Push(dec_patch_[s].Forward(Images(b.image0[s], n)), b.camera_recorded[s]);
  }
  // z reaches every token directly (a shift) as well as through attention to its token.
  Tensor x =
      tensor::Add(tensor::Concat(seq.groups, 1), tensor::Reshape(z_shift_.Forward(z), {n, 1, d}));
  const tensor::AttentionMask mask{seq.KeepMask(n), false};
  for (const auto& block : dec_blocks_) x = block.Forward(x, mask);
  x = dec_norm_.Forward(x);
  DecoderOutput out;
  const int64_t p = options_.patch, num_patches = options_.patches_per_camera();
  for (int s = 0; s < kNumCameraSlots; ++s) {
    if (camera_offset[s] < 0) continue;
    Tensor h = tensor::Slice(x, 1, camera_offset[s], num_patches);
    // Pixels are predicted as a change of the initial frame, which the decoder has.
    out.pixels[s] = tensor::Add(pixel_head_.Forward(h),
                                tensor::Patchify(Images(b.image0[s], n), static_cast<int>(p)));
    out.flow[s] = flow_head_.Forward(h);
    out.flow_patch[s] = flow_patch_head_.Forward(h);
    out.depth[s] = depth_head_.Forward(h);
  }
  if (state_offset >= 0) {
    Tensor h = tensor::Reshape(tensor::Slice(x, 1, state_offset, 1), {n, d});
    out.state = state_head_.Forward(h);  // the standardised change (TransitionBatch::state_change)
  }
  return out;
}

}  // namespace wla3::models::wlam
