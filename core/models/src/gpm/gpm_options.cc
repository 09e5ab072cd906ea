// The GPM's options (gpm.h): variant and phase names, the presets, Validate, and the
// config string that checkpoints carry and FromConfigString reads back. The model is
// gpm.cc's.
#include <sstream>

#include "wla3/models/gpm/gpm.h"
#include "wla3/models/gpm/tokenizer.h"

namespace wla3::models::gpm {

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
  if (Status c = head_crop.Validate(); !c.ok()) return fail("head_crop: " + c.message());
  if (keypoints < 0 || keypoints > 64) return fail("keypoints must be in [0, 64]");
  if (stem_stride != 1 && stem_stride != 2) return fail("stem_stride must be 1 or 2");
  if (keypoints > 0 && image_size < 4 * stem_stride)
    return fail("keypoints need image_size >= 4 * stem_stride");
  if (locate_object && keypoints == 0)
    return fail("locate_object reads the head camera's keypoint token: set keypoints > 0");
  if (locate_at_rest && !locate_object) return fail("locate_at_rest needs locate_object");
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
    if (world_model.head_crop != head_crop) {
      return fail("head_crop '" + head_crop.ToString() + "' differs from the world model's '" +
                  world_model.head_crop.ToString() + "' (H^wm reads the policy's frames)");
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
  // Written only when set, so that checkpoints without a stem keep their config.
  if (keypoints > 0) s << " keypoints=" << keypoints;
  if (keypoints > 0 && stem_stride != 1) s << " stem_stride=" << stem_stride;
  if (relative_actions) s << " relative_actions=1";
  if (locate_object) s << " locate_object=1";
  if (locate_at_rest) s << " locate_at_rest=1";
  if (!head_crop.IsWhole()) s << " head_crop=" << head_crop.ToString();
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
      else if (k == "keypoints")
        o.keypoints = std::stoll(v);
      else if (k == "stem_stride")
        o.stem_stride = std::stoll(v);
      else if (k == "relative_actions")
        o.relative_actions = std::stoll(v) != 0;
      else if (k == "locate_object")
        o.locate_object = std::stoll(v) != 0;
      else if (k == "locate_at_rest")
        o.locate_at_rest = std::stoll(v) != 0;
      else if (k == "head_crop") {
        WLA3_ASSIGN_OR_RETURN(o.head_crop, FrameCrop::Parse(v));
      } else if (k == "dim")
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

}  // namespace wla3::models::gpm
