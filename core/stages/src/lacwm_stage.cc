#include "wla3/stages/lacwm_stage.h"

#include <cmath>
#include <sstream>

#include "wla3/common/hash.h"
#include "wla3/nn/checkpoint.h"
#include "wla3/stages/gpm_dataset.h"
#include "wla3/stages/stage_training.h"

namespace wla3::stages {
namespace {

class LacwmStage final : public Stage {
 public:
  Expected<std::string> Run(StageContext& ctx) override {
    const jobs::StageOptions& so = ctx.options;
    const std::string dir = ctx.attempt.artifact_dir;
    WLA3_ASSIGN_OR_RETURN(lacwm::LacwmOptions o,
                          lacwm::LacwmOptions::Preset(so.GetString("model")));
    o.horizon = static_cast<int>(so.GetInt("horizon"));
    o.p_drop_language = static_cast<float>(so.GetFloat("p_drop_language"));
    o.p_drop_latent = static_cast<float>(so.GetFloat("p_drop_latent"));
    o.lambda_temporal = static_cast<float>(so.GetFloat("lambda_temporal"));
    if (so.GetInt("image_size") > 0) o.image_size = so.GetInt("image_size");
    if (o.image_size % o.patch != 0) {
      return Status::InvalidArgument("lacwm: image_size " + std::to_string(o.image_size) +
                                     " is not a multiple of the " + std::to_string(o.patch) +
                                     " px patch");
    }
    Expected<models::FrameCrop> crop = models::FrameCrop::Parse(so.GetString("head_crop"));
    if (!crop.ok()) return crop.status().WithContext("lacwm option head_crop");
    o.head_crop = *crop;
    PolicyDataOptions dopt;
    dopt.image_size = static_cast<int>(o.image_size);
    dopt.head_crop = o.head_crop;
    dopt.max_episodes = static_cast<int>(so.GetInt("max_episodes"));
    dopt.test_seed_mod = static_cast<int>(so.GetInt("test_seed_mod"));
    const std::string data_dir = ResolvePath(dir, so.GetString("data"));
    const std::string ann_dir = ResolvePath(dir, so.GetString("annotations"));
    ctx.reporter->Log("lacwm: loading episodes from " + data_dir + " with annotations from " +
                      ann_dir);
    Expected<std::vector<gpm::PolicyEpisode>> train = LoadPolicyEpisodes(data_dir, ann_dir, dopt);
    if (!train.ok()) return train.status().WithContext("lacwm data");
    o.vocabulary = gpm::Tokenizer::Build(Instructions(*train)).Serialize();
    WLA3_RETURN_IF_ERROR(o.Validate().WithContext("lacwm"));
    const int64_t global_batch = so.GetInt("global_batch");
    LacwmTrainModel model(&*train, o, ctx.attempt.seed, global_batch);
    if (model.num_candidates() == 0) {
      return Status::InvalidArgument(
          "lacwm: no episode in " + data_dir + " has an annotation (" + ann_dir +
          ") and more than horizon = " + std::to_string(o.horizon) + " steps");
    }
    const std::string config = o.ConfigString();
    StageTraining t;
    t.name = "lacwm";
    t.branch_names = {"velocity", "temporal"};
    t.branch_weights = {1.0f, o.lambda_temporal};
    t.normalise = false;
    t.total_steps = so.GetInt("steps");
    // Exact checkpoints (parameters, AdamW moments, loop state): a rescheduled attempt
    // continues as the uninterrupted run would.
    t.model_config = config;
    t.arena = &model.arena();
    WLA3_ASSIGN_OR_RETURN(StageTrainingResult r, RunStageTraining(ctx, &model, t, global_batch));

    std::ostringstream out;
    out << "{\"rank\": " << ctx.attempt.rank << ", \"steps\": " << t.total_steps
        << ", \"world\": " << r.result.world << ", \"episodes\": " << train->size()
        << ", \"candidates\": " << model.num_candidates()
        << ", \"first_velocity\": " << JsonValue(r.first_loss.empty() ? NAN : r.first_loss[0])
        << ", \"loss_velocity\": " << JsonValue(r.result.branch_loss[0])
        << ", \"loss_temporal\": " << JsonValue(r.result.branch_loss[1]) << ", \"param_hash\": \""
        << Hex64(r.result.param_hash) << "\", \"samples_per_s\": " << r.result.samples_per_s;
    if (ctx.attempt.rank == 0 && dopt.test_seed_mod > 0) {
      dopt.held_out = true;
      Expected<std::vector<gpm::PolicyEpisode>> test = LoadPolicyEpisodes(data_dir, ann_dir, dopt);
      if (test.ok()) {
        const int flow_steps = static_cast<int>(so.GetInt("eval_flow_steps"));
        LacwmEvaluation ev =
            EvaluateLacwm(model.model(), *test, static_cast<int>(so.GetInt("eval_stride")),
                          flow_steps, ctx.attempt.seed ^ 0x6576616cULL);
        std::ostringstream j;
        j << "{\"held_out_episodes\": " << test->size() << ", \"samples\": " << ev.samples
          << ", \"flow_steps\": " << flow_steps
          << ", \"mse_latent_and_language\": " << JsonValue(ev.mse_latent_and_language)
          << ", \"mse_latent\": " << JsonValue(ev.mse_latent)
          << ", \"mse_language\": " << JsonValue(ev.mse_language)
          << ", \"mse_observation\": " << JsonValue(ev.mse_observation)
          << ", \"mse_zero\": " << JsonValue(ev.mse_zero) << "}";
        WLA3_RETURN_IF_ERROR(WriteFileAtomic(dir + "/lacwm_eval.json", j.str()));
        ctx.reporter->Log("lacwm: held-out future-feature MSE " + j.str());
        out << ", \"eval_mse_latent_and_language\": " << JsonValue(ev.mse_latent_and_language)
            << ", \"eval_mse_latent\": " << JsonValue(ev.mse_latent)
            << ", \"eval_mse_language\": " << JsonValue(ev.mse_language)
            << ", \"eval_mse_observation\": " << JsonValue(ev.mse_observation);
      } else {
        ctx.reporter->Log("lacwm: no held-out episodes to evaluate (" + test.status().ToString() +
                          ")");
      }
    }
    out << ", \"checkpoint\": \"" << r.final_checkpoint << "\"}";
    return out.str();
  }
};

}  // namespace

std::unique_ptr<Stage> MakeLacwmStage() { return std::make_unique<LacwmStage>(); }

}  // namespace wla3::stages
