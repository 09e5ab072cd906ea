// wla3_make_gpm_checkpoint: writes a gpm_post checkpoint of a randomly initialised
// (untrained) GPM through the model's own checkpoint path, for the policy service's
// integration test and latency benchmark, which need a real checkpoint of the right
// kind and size but not a trained one.
//
//   wla3_make_gpm_checkpoint --preset tiny --out /tmp/tiny.ckpt [--seed 1]
//
// The normalisation statistics (gpm.norm.*) are set for agibot_g1 the way a dataset of
// the G1 resting near its home pose would set them (mean: the home pose with half-open
// grippers; std: 0.02 rad, 0.005 m), so that the untrained model's chunks land near the
// robot's pose and pass the service's limit and jump checks. The model is untrained:
// its chunks are not meant to solve any task.
#include <CLI/CLI.hpp>
#include <iostream>

#include "wla3/models/gpm/gpm.h"
#include "wla3/models/gpm/tokenizer.h"
#include "wla3/nn/checkpoint.h"

using namespace wla3;
namespace gpm = wla3::models::gpm;

int main(int argc, char** argv) {
  CLI::App app{"wla3_make_gpm_checkpoint: an untrained gpm_post checkpoint"};
  std::string preset = "tiny", out, variant = "baseline";
  uint64_t seed = 1;
  app.add_option("--preset", preset, "tiny or small")->capture_default_str();
  app.add_option("--variant", variant, "baseline (no LAC-WM needed)")->capture_default_str();
  app.add_option("--out", out, "checkpoint file")->required();
  app.add_option("--seed", seed, "parameter initialisation seed")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  auto o = gpm::GpmOptions::Preset(preset);
  if (!o.ok()) {
    std::cerr << o.status().ToString() << "\n";
    return 2;
  }
  auto v = gpm::ParseVariant(variant);
  if (!v.ok() || *v != gpm::Variant::kBaseline) {
    std::cerr << "only --variant baseline is made here (other variants need a LAC-WM)\n";
    return 2;
  }
  o->variant = *v;
  o->phase = gpm::Phase::kPost;
  o->vocabulary =
      gpm::Tokenizer::Build({"place the eraser on the shelf", "put the charger onto the shelf",
                             "put the pencil case on the shelf", "place the stapler on the shelf",
                             "put the book on the bookshelf", "throw the trash into the bin"})
          .Serialize();
  if (Status st = o->Validate(); !st.ok()) {
    std::cerr << st.ToString() << "\n";
    return 2;
  }
  nn::ParameterArena arena(seed);
  gpm::GpmModel model(arena, *o);
  const int g1 = gpm::EmbodimentIndex("agibot_g1");
  const double home[7] = {-0.45, 0.12, 0.0, -1.9, 0.0, 2.35, 0.0};
  auto set_row = [&](const char* name, int cols, auto value) {
    const nn::ParamId id = arena.Find(name);
    if (id < 0) return false;
    float* p = arena.data() + arena.info(id).offset + static_cast<size_t>(g1) * cols;
    for (int j = 0; j < cols; ++j) p[j] = value(j);
    return true;
  };
  // G1 native layout: left j1..j7, right j1..j7 (j2, j3, j5, j7 mirrored), 2 grippers.
  auto mean = [&](int j) -> float {
    if (j >= 16) return 0.0f;
    if (j >= 14) return 0.04f;
    const int k = j % 7;
    const bool mirror = j >= 7 && (k == 1 || k == 2 || k == 4 || k == 6);
    return static_cast<float>(mirror ? -home[k] : home[k]);
  };
  auto std_ = [&](int j) -> float { return j < 14 ? 0.02f : (j < 16 ? 0.005f : 1.0f); };
  if (!set_row("gpm.norm.action_mean", gpm::kActionDim, mean) ||
      !set_row("gpm.norm.action_std", gpm::kActionDim, std_) ||
      !set_row("gpm.norm.state_mean", gpm::kPolicyStateDim, mean) ||
      !set_row("gpm.norm.state_std", gpm::kPolicyStateDim,
               [](int j) { return j < 14 ? 0.5f : (j < 16 ? 0.04f : 1.0f); })) {
    std::cerr << "the GPM has no gpm.norm.* parameters\n";
    return 3;
  }
  if (Status st = nn::SaveCheckpoint(out, o->ConfigString(), arena, nn::TrainingState{});
      !st.ok()) {
    std::cerr << st.ToString() << "\n";
    return 3;
  }
  std::cout << "wrote " << out << ": untrained gpm_post " << preset << " " << variant << ", "
            << arena.num_parameters() << " parameters\n";
  return 0;
}
