#include "wla3/models/lacwm/lacwm.h"

#include <cmath>
#include <sstream>

#include "wla3/common/check.h"
#include "wla3/models/gpm/tokenizer.h"
#include "wla3/nn/embedding.h"
#include "wla3/tensor/rng.h"

namespace wla3::models::lacwm {

using tensor::Shape;

Expected<LacwmOptions> LacwmOptions::Preset(const std::string& name) {
  LacwmOptions o;
  if (name == "tiny") return o;
  if (name == "small") {
    o.dim = 128;
    o.layers = 4;
    o.horizon = 6;
    o.feature_dim = 48;
    return o;
  }
  return Status::InvalidArgument("lacwm preset '" + name + "': expected tiny or small");
}

Status LacwmOptions::Validate() const {
  auto fail = [](const std::string& m) { return Status::InvalidArgument("lacwm options: " + m); };
  if (image_size < 1 || patch < 1 || image_size % patch != 0) {
    return fail("image_size must be a positive multiple of patch");
  }
  if (Status c = head_crop.Validate(); !c.ok()) return fail("head_crop: " + c.message());
  if (feature_dim < 1) return fail("feature_dim must be >= 1");
  if (horizon < 2) return fail("horizon must be >= 2 (the temporal term needs two positions)");
  if (dim < 1 || num_heads < 1 || dim % num_heads != 0) {
    return fail("dim must be a positive multiple of num_heads");
  }
  if (layers < 1) return fail("layers must be >= 1");
  if (max_words < 1) return fail("max_words must be >= 1");
  if (!(p_drop_language >= 0 && p_drop_language <= 1)) return fail("p_drop_language in [0, 1]");
  if (!(p_drop_latent >= 0 && p_drop_latent <= 1)) return fail("p_drop_latent in [0, 1]");
  if (!(lambda_temporal >= 0)) return fail("lambda_temporal must be >= 0");
  if (!gpm::Tokenizer::Parse(vocabulary).ok()) return fail("vocabulary does not parse");
  return Status::Ok();
}

int64_t LacwmOptions::vocabulary_size() const {
  Expected<gpm::Tokenizer> t = gpm::Tokenizer::Parse(vocabulary);
  return t.ok() ? t->size() : 2;
}

std::string LacwmOptions::ConfigString() const {
  std::ostringstream s;
  s << "lacwm image_size=" << image_size << " patch=" << patch << " feature_dim=" << feature_dim
    << " horizon=" << horizon << " dim=" << dim << " num_heads=" << num_heads
    << " layers=" << layers << " max_words=" << max_words << " vocabulary=" << vocabulary;
  // Written only when set, so that the configs of uncropped checkpoints stay as they were.
  if (!head_crop.IsWhole()) s << " head_crop=" << head_crop.ToString();
  return s.str();
}

Expected<LacwmOptions> LacwmOptions::FromConfigString(const std::string& config) {
  std::istringstream in(config);
  std::string kind;
  in >> kind;
  if (kind != "lacwm") {
    return Status::InvalidArgument("not a lacwm model config (starts with '" + kind + "')");
  }
  LacwmOptions o;
  std::string kv;
  while (in >> kv) {
    const size_t eq = kv.find('=');
    if (eq == std::string::npos) return Status::InvalidArgument("lacwm config: bad item " + kv);
    const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    try {
      if (k == "image_size")
        o.image_size = std::stoll(v);
      else if (k == "patch")
        o.patch = std::stoll(v);
      else if (k == "feature_dim")
        o.feature_dim = std::stoll(v);
      else if (k == "horizon")
        o.horizon = std::stoi(v);
      else if (k == "dim")
        o.dim = std::stoll(v);
      else if (k == "num_heads")
        o.num_heads = std::stoi(v);
      else if (k == "layers")
        o.layers = std::stoi(v);
      else if (k == "max_words")
        o.max_words = std::stoi(v);
      else if (k == "vocabulary")
        o.vocabulary = v;
      else if (k == "head_crop") {
        WLA3_ASSIGN_OR_RETURN(o.head_crop, FrameCrop::Parse(v));
      } else
        return Status::InvalidArgument("lacwm config: unknown key " + k);
    } catch (const std::exception&) {
      return Status::InvalidArgument("lacwm config: bad value in " + kv);
    }
  }
  WLA3_RETURN_IF_ERROR(o.Validate());
  return o;
}

ConditionMode SampleConditionMode(uint64_t seed, const LacwmOptions& options) {
  ConditionMode m;
  m.language = tensor::CounterUniform(seed ^ 0x6c616e67ULL, 0) >= options.p_drop_language;
  m.latent = tensor::CounterUniform(seed ^ 0x6c61746eULL, 1) >= options.p_drop_latent;
  return m;
}

LacwmBatch::LacwmBatch(const LacwmOptions& o, int64_t n_) : n(n_) {
  const size_t frame_size = static_cast<size_t>(3 * o.image_size * o.image_size);
  const size_t nn = static_cast<size_t>(n);
  frame.assign(nn * frame_size, 0.0f);
  future.assign(nn * static_cast<size_t>(o.horizon) * frame_size, 0.0f);
  words.assign(nn * static_cast<size_t>(o.max_words), gpm::Tokenizer::kPadId);
  latents.assign(nn * static_cast<size_t>(o.horizon) * kLatentDim, 0.0f);
  keep_language.assign(nn, 1.0f);
  keep_latent.assign(nn, 1.0f);
  tau.assign(nn, 0.5f);
  noise.assign(nn * static_cast<size_t>(o.horizon * o.patches() * o.feature_dim), 0.0f);
}

LacwmModel::LacwmModel(nn::ParameterArena& arena, const LacwmOptions& o)
    : options_(o), arena_(&arena) {
  WLA3_CHECK(o.Validate().ok()) << o.Validate().ToString();
  const int64_t P = o.patches(), D = o.dim, pix = 3 * o.patch * o.patch;
  evis_ = arena.Add("lacwm.evis.proj", {o.feature_dim, pix},
                    nn::Init::Normal(0.0f, 1.0f / std::sqrt(static_cast<float>(pix))));
  frame_pos_ = arena.Add("lacwm.frame_pos", {P, D}, nn::Init::Normal(0.0f, 0.02f));
  words_ = arena.Add("lacwm.words", {o.vocabulary_size(), D}, nn::Init::Normal(0.0f, 0.02f));
  word_pos_ = arena.Add("lacwm.word_pos", {o.max_words, D}, nn::Init::Normal(0.0f, 0.02f));
  latent_pos_ = arena.Add("lacwm.latent_pos", {o.horizon, D}, nn::Init::Normal(0.0f, 0.02f));
  future_pos_ = arena.Add("lacwm.future_pos", {o.horizon * P, D}, nn::Init::Normal(0.0f, 0.02f));
  frame_in_ = nn::Linear(arena, "lacwm.frame_in", o.feature_dim, D);
  latent_in_ = nn::Linear(arena, "lacwm.latent_in", kLatentDim, D);
  future_in_ = nn::Linear(arena, "lacwm.future_in", o.feature_dim, D);
  time_fc1_ = nn::Linear(arena, "lacwm.time.fc1", D, D);
  time_fc2_ = nn::Linear(arena, "lacwm.time.fc2", D, D);
  for (int i = 0; i < o.layers; ++i) {
    blocks_.emplace_back(arena, "lacwm.blocks." + std::to_string(i),
                         nn::TransformerBlockOptions{.dim = D, .num_heads = o.num_heads});
  }
  norm_ = nn::LayerNorm(arena, "lacwm.norm", D);
  head_ = nn::Linear(arena, "lacwm.head", D, o.feature_dim);
  latent_mean_ = arena.Add("lacwm.norm.latent_mean", {kLatentDim}, nn::Init::Zeros(), false);
  latent_std_ = arena.Add("lacwm.norm.latent_std", {kLatentDim}, nn::Init::Ones(), false);
  arena.SetFrozen("lacwm.evis.");
  arena.SetFrozen("lacwm.norm.");
}

const float* LacwmModel::latent_mean() const {
  return arena_->data() + arena_->info(latent_mean_).offset;
}
const float* LacwmModel::latent_std() const {
  return arena_->data() + arena_->info(latent_std_).offset;
}
void LacwmModel::SetLatentStatistics(const float* mean, const float* std) {
  float* m = arena_->data() + arena_->info(latent_mean_).offset;
  float* s = arena_->data() + arena_->info(latent_std_).offset;
  for (int j = 0; j < kLatentDim; ++j) {
    WLA3_CHECK_GT(std[j], 0.0f);
    m[j] = mean[j];
    s[j] = std[j];
  }
}

Tensor LacwmModel::VisualFeatures(const Tensor& frames) const {
  tensor::NoGradGuard no_grad;
  Tensor patches =
      tensor::Patchify(tensor::AddScalar(frames, -0.5f), static_cast<int>(options_.patch));
  return tensor::Linear(patches, arena_->View(evis_), Tensor());
}

Tensor LacwmModel::Run(const Tensor& frame, const std::vector<int64_t>& words,
                       const Tensor* latents, const Tensor* x, const std::vector<float>* tau,
                       const std::vector<float>& keep_language,
                       const std::vector<float>& keep_latent) const {
  const LacwmOptions& o = options_;
  const int64_t n = frame.dim(0), P = o.patches(), W = o.max_words, H = o.horizon, D = o.dim;
  std::vector<Tensor> parts;
  Tensor f = VisualFeatures(frame);
  parts.push_back(tensor::Add(frame_in_.Forward(f), arena_->View(frame_pos_)));
  Tensor w = tensor::Reshape(tensor::IndexSelect(arena_->View(words_), 0, words), {n, W, D});
  parts.push_back(tensor::Add(w, arena_->View(word_pos_)));
  const bool with_latent = latents != nullptr;
  const bool with_future = x != nullptr;
  if (with_latent) {
    parts.push_back(tensor::Add(latent_in_.Forward(*latents), arena_->View(latent_pos_)));
  }
  if (with_future) {
    Tensor t = Tensor::FromVector({n}, *tau);
    Tensor temb = time_fc2_.Forward(time_fc1_.ForwardGelu(nn::SinusoidalTimeEmbedding(t, D)));
    Tensor fut = tensor::Add(future_in_.Forward(*x), arena_->View(future_pos_));
    parts.push_back(tensor::Add(fut, tensor::Reshape(temb, {n, 1, D})));
  }
  Tensor tokens = tensor::Concat(parts, 1);
  const int64_t S = tokens.dim(1);
  // Token groups: 0 frame, 1 words, 2 latents, 3 future.
  std::vector<int> group(static_cast<size_t>(S));
  for (int64_t s = 0; s < S; ++s) {
    group[s] = s < P ? 0 : s < P + W ? 1 : (with_latent && s < P + W + H) ? 2 : 3;
  }
  std::vector<float> keep(static_cast<size_t>(n * S * S), 0.0f);
  for (int64_t b = 0; b < n; ++b) {
    for (int64_t k = 0; k < S; ++k) {
      const int gk = group[k];
      bool present = true;
      if (gk == 1) {
        present = keep_language[b] > 0.5f && words[b * W + (k - P)] != gpm::Tokenizer::kPadId;
      } else if (gk == 2) {
        present = keep_latent[b] > 0.5f;
      }
      if (!present) continue;
      for (int64_t q = 0; q < S; ++q) {
        const int gq = group[q];
        // Frame and word tokens form one causal block (rank 1), latents rank 2, future 3.
        const int rq = gq <= 1 ? 1 : gq, rk = gk <= 1 ? 1 : gk;
        if (rk <= rq) keep[(b * S + q) * S + k] = 1.0f;
      }
    }
  }
  tensor::AttentionMask mask{Tensor::FromVector({n, S, S}, keep), false};
  for (const nn::TransformerBlock& block : blocks_) tokens = block.Forward(tokens, mask);
  return norm_.Forward(tokens);
}

Tensor LacwmModel::Velocity(const LacwmBatch& b, const Tensor& x) const {
  const LacwmOptions& o = options_;
  const int64_t n = b.n, S = o.image_size, P = o.patches(), W = o.max_words, H = o.horizon;
  Tensor frame = Tensor::FromVector({n, 3, S, S}, b.frame);
  Tensor lat = Tensor::FromVector({n, H, kLatentDim}, b.latents);
  Tensor h = Run(frame, b.words, &lat, &x, &b.tau, b.keep_language, b.keep_latent);
  return head_.Forward(tensor::Slice(h, 1, P + W + H, H * P));
}

LacwmOutput LacwmModel::Forward(const LacwmBatch& b) const {
  const LacwmOptions& o = options_;
  const int64_t n = b.n, S = o.image_size, P = o.patches(), H = o.horizon, F = o.feature_dim;
  Tensor y = tensor::Reshape(VisualFeatures(Tensor::FromVector({n * H, 3, S, S}, b.future)),
                             {n, H * P, F});
  Tensor eps = Tensor::FromVector({n, H * P, F}, b.noise);
  Tensor tau = Tensor::FromVector({n, 1, 1}, b.tau);
  Tensor x =
      tensor::Add(tensor::Mul(tensor::AddScalar(tensor::Neg(tau), 1.0f), eps), tensor::Mul(tau, y));
  LacwmOutput out;
  out.v_star = tensor::Sub(y, eps).Detach();
  out.v_hat = Velocity(b, x.Detach());
  return out;
}

Tensor LacwmModel::FirstFrameFeatures(const Tensor& frame,
                                      const std::vector<int64_t>& words) const {
  const int64_t n = frame.dim(0);
  std::vector<float> keep_language(static_cast<size_t>(n), 1.0f),
      keep_latent(static_cast<size_t>(n), 0.0f);
  Tensor h = Run(frame, words, nullptr, nullptr, nullptr, keep_language, keep_latent);
  return tensor::Slice(h, 1, 0, options_.patches());
}

LacwmLossSums LacwmLosses(const LacwmOutput& out, const LacwmOptions& o) {
  const int64_t n = out.v_hat.dim(0), H = o.horizon, P = o.patches(), F = o.feature_dim;
  LacwmLossSums l;
  Tensor diff = tensor::Sub(out.v_hat, out.v_star);
  l.velocity = tensor::SumAll(tensor::Square(diff));
  l.count_velocity = static_cast<double>(n * H * P * F);
  Tensor d4 = tensor::Reshape(diff, {n, H, P, F});
  // D v_hat - D v* = D (v_hat - v*): the difference operator is linear.
  Tensor dd = tensor::Sub(tensor::Slice(d4, 1, 1, H - 1), tensor::Slice(d4, 1, 0, H - 1));
  l.temporal = tensor::SumAll(tensor::Square(dd));
  l.count_temporal = static_cast<double>(n * (H - 1) * P * F);
  return l;
}

}  // namespace wla3::models::lacwm
