#include "wla3/stages/gpm_mid_stage.h"

#include <cmath>
#include <sstream>

#include "wla3/common/hash.h"
#include "wla3/nn/checkpoint.h"
#include "wla3/stages/gpm_dataset.h"
#include "wla3/stages/stage_training.h"

namespace wla3::stages {

Status LoadWorldModelInto(const std::string& path, nn::ParameterArena* arena) {
  Expected<nn::CheckpointInfo> info = nn::InspectCheckpoint(path);
  if (!info.ok()) return info.status().WithContext("lacwm checkpoint " + path);
  Expected<lacwm::LacwmOptions> o = lacwm::LacwmOptions::FromConfigString(info->model_config);
  if (!o.ok()) {
    return Status::FailedPrecondition("checkpoint " + path +
                                      " is not a lacwm checkpoint: " + o.status().ToString());
  }
  nn::ParameterArena wm_arena(0);
  lacwm::LacwmModel wm(wm_arena, *o);
  nn::TrainingState state;
  WLA3_RETURN_IF_ERROR(nn::LoadCheckpoint(path, info->model_config, wm_arena, &state)
                           .WithContext("lacwm checkpoint " + path));
  WLA3_ASSIGN_OR_RETURN(int copied, arena->CopyMatchingFrom(wm_arena));
  if (copied != static_cast<int>(wm_arena.params().size())) {
    return Status::FailedPrecondition(
        "lacwm checkpoint " + path + ": only " + std::to_string(copied) + " of " +
        std::to_string(wm_arena.params().size()) + " parameters match the policy's world model");
  }
  return Status::Ok();
}

namespace {

class GpmMidStage final : public Stage {
 public:
  Expected<std::string> Run(StageContext& ctx) override {
    const jobs::StageOptions& so = ctx.options;
    const std::string dir = ctx.attempt.artifact_dir;
    WLA3_ASSIGN_OR_RETURN(gpm::GpmOptions o, gpm::GpmOptions::Preset(so.GetString("model")));
    WLA3_ASSIGN_OR_RETURN(o.variant, gpm::ParseVariant(so.GetString("variant")));
    o.phase = gpm::Phase::kMid;
    if (so.GetInt("image_size") > 0) o.image_size = so.GetInt("image_size");
    o.keypoints = so.GetInt("keypoints");
    o.patch = so.GetInt("patch");
    o.stem_stride = so.GetInt("stem_stride");
    o.relative_actions = so.GetBool("relative_actions");
    o.locate_object = so.GetBool("locate_object");
    o.locate_at_rest = so.GetBool("locate_at_rest");
    Expected<models::FrameCrop> crop = models::FrameCrop::Parse(so.GetString("head_crop"));
    if (!crop.ok()) return crop.status().WithContext("gpm_mid option head_crop");
    o.head_crop = *crop;
    const std::string lacwm_path = ResolvePath(dir, so.GetString("lacwm"));
    if (o.HasWorldModel()) {
      // Architecture and vocabulary come from the world model the policy reads.
      Expected<nn::CheckpointInfo> info = nn::InspectCheckpoint(lacwm_path);
      if (!info.ok()) return info.status().WithContext("gpm_mid: lacwm checkpoint");
      Expected<lacwm::LacwmOptions> wo = lacwm::LacwmOptions::FromConfigString(info->model_config);
      if (!wo.ok()) {
        return Status::FailedPrecondition("gpm_mid: " + lacwm_path + " is not a lacwm checkpoint");
      }
      o.world_model = *wo;
      o.vocabulary = wo->vocabulary;
      // H^wm reads the policy's frames, so both see one size.
      if (so.GetInt("image_size") > 0 && so.GetInt("image_size") != wo->image_size) {
        return Status::InvalidArgument(
            "gpm_mid: image_size " + std::to_string(so.GetInt("image_size")) +
            " differs from the lacwm checkpoint's " + std::to_string(wo->image_size) + " (" +
            lacwm_path + "); set the lacwm stage's image_size too, or 0 to follow it");
      }
      o.image_size = wo->image_size;
      if (!o.head_crop.IsWhole() && o.head_crop != wo->head_crop) {
        return Status::InvalidArgument(
            "gpm_mid: head_crop '" + o.head_crop.ToString() + "' differs from the lacwm " +
            "checkpoint's '" + wo->head_crop.ToString() + "' (" + lacwm_path +
            "); set the lacwm stage's head_crop too, or leave it empty to follow it");
      }
      o.head_crop = wo->head_crop;
    }
    PolicyDataOptions dopt;
    dopt.image_size = static_cast<int>(o.image_size);
    dopt.head_crop = o.head_crop;
    dopt.max_episodes = static_cast<int>(so.GetInt("max_episodes"));
    dopt.test_seed_mod = static_cast<int>(so.GetInt("test_seed_mod"));
    dopt.successful_only = !so.GetBool("train_on_failed");
    const std::vector<std::string> data_dir = ResolvePaths(dir, so.GetString("data"));
    const std::string ann_dir = ResolvePath(dir, so.GetString("annotations"));
    ctx.reporter->Log("gpm_mid: loading episodes from " + so.GetString("data"));
    Expected<std::vector<gpm::PolicyEpisode>> train = LoadPolicyEpisodes(data_dir, ann_dir, dopt);
    if (!train.ok()) return train.status().WithContext("gpm_mid data");
    if (!o.HasWorldModel()) o.vocabulary = gpm::Tokenizer::Build(Instructions(*train)).Serialize();
    o.sla_dim = 0;
    for (const gpm::PolicyEpisode& ep : *train) {
      if (ep.sla_dim > 0) o.sla_dim = ep.sla_dim;
    }
    if (o.sla_dim == 0) {
      if (o.HasLatentBranch() || o.HasSemantic()) {
        return Status::InvalidArgument("gpm_mid: variant " + gpm::VariantName(o.variant) +
                                       " needs WLAM annotations and none were found in " + ann_dir);
      }
      o.sla_dim = 1;  // unused by the variant; keeps the options valid
    }
    WLA3_RETURN_IF_ERROR(o.Validate().WithContext("gpm_mid"));
    nn::ParameterArena arena(ctx.attempt.seed);
    gpm::GpmModel model(arena, o);
    gpm::SetStatistics(*train, &model);
    if (o.HasWorldModel())
      WLA3_RETURN_IF_ERROR(LoadWorldModelInto(lacwm_path, &arena).WithContext("gpm_mid"));
    const std::string config = o.ConfigString();
    const int64_t global_batch = so.GetInt("global_batch");
    WLA3_ASSIGN_OR_RETURN(const GpmSampling sampling,
                          ReadGpmSampling(so, *train, o.image_size, "gpm_mid"));
    GpmTrainModel trainer(&*train, &model, &arena, ctx.attempt.seed, global_batch, sampling);
    StageTraining t;
    t.name = "gpm_mid";
    t.branch_names = {"lat", "rob", "sem", "obj"};
    t.branch_weights = {static_cast<float>(so.GetFloat("lambda_lat")),
                        static_cast<float>(so.GetFloat("lambda_rob")),
                        static_cast<float>(so.GetFloat("lambda_sem")),
                        static_cast<float>(so.GetFloat("lambda_obj"))};
    // The EMA normalises the flow-matching branches and the object regression: L_sem
    // enters plain (paper 3.2: L = lambda_lat L~_lat + lambda_rob L~_rob + lambda_sem L_sem).
    t.branch_normalise = {true, true, false, true};
    t.total_steps = so.GetInt("steps");
    t.model_config = config;
    t.arena = &arena;
    WLA3_ASSIGN_OR_RETURN(StageTrainingResult r, RunStageTraining(ctx, &trainer, t, global_batch));
    std::ostringstream out;
    out << "{\"rank\": " << ctx.attempt.rank << ", \"variant\": \"" << gpm::VariantName(o.variant)
        << "\", \"steps\": " << t.total_steps << ", \"world\": " << r.result.world
        << ", \"episodes\": " << train->size() << ", \"parameters\": " << arena.num_parameters();
    for (int b = 0; b < gpm::kNumBranches; ++b) {
      out << ", \"first_" << t.branch_names[b]
          << "\": " << JsonValue(r.first_loss.empty() ? NAN : r.first_loss[b]) << ", \"loss_"
          << t.branch_names[b] << "\": " << JsonValue(r.result.branch_loss[b]) << ", \"ema_"
          << t.branch_names[b] << "\": " << JsonValue(r.result.ema[b]);
    }
    out << ", \"param_hash\": \"" << Hex64(r.result.param_hash)
        << "\", \"samples_per_s\": " << r.result.samples_per_s << ", \"checkpoint\": \""
        << r.final_checkpoint << "\"}";
    return out.str();
  }
};

}  // namespace

std::unique_ptr<Stage> MakeGpmMidStage() { return std::make_unique<GpmMidStage>(); }

}  // namespace wla3::stages
