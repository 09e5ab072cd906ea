#include "wla3/stages/gpm_post_stage.h"

#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

#include "wla3/common/hash.h"
#include "wla3/nn/checkpoint.h"
#include "wla3/stages/gpm_dataset.h"
#include "wla3/stages/open_loop_eval.h"
#include "wla3/stages/stage_training.h"

namespace wla3::stages {
namespace {

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s + ",") {
    if (c == ',') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else if (c != ' ') {
      cur.push_back(c);
    }
  }
  return out;
}

class GpmPostStage final : public Stage {
 public:
  Expected<std::string> Run(StageContext& ctx) override {
    const jobs::StageOptions& so = ctx.options;
    const std::string dir = ctx.attempt.artifact_dir;
    const std::string init = ResolvePath(dir, so.GetString("init"));
    Expected<nn::CheckpointInfo> info = nn::InspectCheckpoint(init);
    if (!info.ok()) return info.status().WithContext("gpm_post: init checkpoint");
    Expected<gpm::GpmOptions> mid = gpm::GpmOptions::FromConfigString(info->model_config);
    if (!mid.ok() || mid->phase != gpm::Phase::kMid) {
      return Status::FailedPrecondition("gpm_post: " + init + " is not a gpm_mid checkpoint (" +
                                        info->model_config.substr(0, info->model_config.find(' ')) +
                                        ")");
    }
    nn::ParameterArena mid_arena(0);
    gpm::GpmModel mid_model(mid_arena, *mid);
    nn::TrainingState mid_state;
    WLA3_RETURN_IF_ERROR(nn::LoadCheckpoint(init, info->model_config, mid_arena, &mid_state)
                             .WithContext("gpm_post: init checkpoint"));
    gpm::GpmOptions o = *mid;
    o.phase = gpm::Phase::kPost;  // no q_sem, no SLA head, no L_sem
    nn::ParameterArena arena(ctx.attempt.seed);
    gpm::GpmModel model(arena, o);
    // Everything but gpm.sem.* (and its standardisation tables) carries over; the
    // post-training model has nothing of its own, so a parameter left at its
    // initialisation is a broken checkpoint or model, and is refused by name.
    WLA3_ASSIGN_OR_RETURN(int copied, arena.CopyMatchingFrom(mid_arena));
    const std::vector<std::string> missing = arena.MissingFrom(mid_arena);
    if (!missing.empty()) {
      std::string names;
      for (size_t i = 0; i < missing.size() && i < 5; ++i) names += (i ? ", " : "") + missing[i];
      return Status::FailedPrecondition(
          "gpm_post: init checkpoint " + init + " gave " + std::to_string(copied) + " of " +
          std::to_string(arena.params().size()) + " parameters; " + std::to_string(missing.size()) +
          " have no source in it (" + names + (missing.size() > 5 ? ", ..." : "") + ")");
    }

    PolicyDataOptions dopt;
    dopt.image_size = static_cast<int>(o.image_size);
    dopt.head_crop = o.head_crop;
    dopt.max_episodes = static_cast<int>(so.GetInt("max_episodes"));
    dopt.test_seed_mod = static_cast<int>(so.GetInt("test_seed_mod"));
    dopt.successful_only = !so.GetBool("train_on_failed");
    dopt.tasks = SplitList(so.GetString("tasks"));
    const std::vector<std::string> data_dir = ResolvePaths(dir, so.GetString("data"));
    const std::string ann_dir = ResolvePath(dir, so.GetString("annotations"));
    Expected<std::vector<gpm::PolicyEpisode>> train = LoadPolicyEpisodes(data_dir, ann_dir, dopt);
    if (!train.ok()) return train.status().WithContext("gpm_post data");
    const std::string config = o.ConfigString();
    const int64_t global_batch = so.GetInt("global_batch");
    WLA3_ASSIGN_OR_RETURN(const GpmSampling sampling,
                          ReadGpmSampling(so, *train, o.image_size, "gpm_post"));
    GpmTrainModel trainer(&*train, &model, &arena, ctx.attempt.seed, global_batch, sampling);
    StageTraining t;
    t.name = "gpm_post";
    t.branch_names = {"lat", "rob", "sem", "obj"};
    t.branch_weights = {static_cast<float>(so.GetFloat("lambda_lat")),
                        static_cast<float>(so.GetFloat("lambda_rob")), 0.0f,
                        static_cast<float>(so.GetFloat("lambda_obj"))};
    // As in gpm_mid (L_sem has no target and weight 0 here).
    t.branch_normalise = {true, true, false, true};
    t.total_steps = so.GetInt("steps");
    t.model_config = config;
    t.arena = &arena;
    WLA3_ASSIGN_OR_RETURN(StageTrainingResult r, RunStageTraining(ctx, &trainer, t, global_batch));
    std::ostringstream out;
    out << "{\"rank\": " << ctx.attempt.rank << ", \"variant\": \"" << gpm::VariantName(o.variant)
        << "\", \"steps\": " << t.total_steps << ", \"world\": " << r.result.world
        << ", \"episodes\": " << train->size()
        << ", \"loss_lat\": " << JsonValue(r.result.branch_loss[gpm::kBranchLatent])
        << ", \"loss_rob\": " << JsonValue(r.result.branch_loss[gpm::kBranchRobot])
        << ", \"loss_obj\": " << JsonValue(r.result.branch_loss[gpm::kBranchObject])
        << ", \"param_hash\": \"" << Hex64(r.result.param_hash)
        << "\", \"samples_per_s\": " << r.result.samples_per_s;
    if (ctx.attempt.rank == 0 && dopt.test_seed_mod > 0) {
      dopt.held_out = true;
      Expected<std::vector<gpm::PolicyEpisode>> test = LoadPolicyEpisodes(data_dir, ann_dir, dopt);
      if (test.ok()) {
        OpenLoopOptions oo;
        oo.stride = static_cast<int>(so.GetInt("eval_stride"));
        oo.flow_steps = static_cast<int>(so.GetInt("eval_flow_steps"));
        oo.seed = static_cast<uint64_t>(so.GetInt("eval_seed"));
        const OpenLoopEvaluation ev = EvaluateOpenLoop(model, *test, *train, oo);
        auto score = [](const OpenLoopScore& s) {
          return nlohmann::json{{"mse", s.mse},
                                {"joint_rmse_rad", s.joint_rmse_rad},
                                {"gripper_rmse_m", s.gripper_rmse_m}};
        };
        // NaN (nothing to score) is written as null.
        const nlohmann::json j = {
            {"variant", gpm::VariantName(o.variant)},
            {"held_out_episodes", test->size()},
            {"chunks", ev.chunks},
            {"coordinates", ev.coordinates},
            {"flow_steps", oo.flow_steps},
            {"eval_seed", oo.seed},
            {"mse", ev.policy.mse},
            {"mse_mean_action", ev.mean_action.mse},
            {"mse_first_step", ev.mse_first_step},
            {"mse_first_step_mean_action", ev.mse_first_step_mean_action},
            {"policy", score(ev.policy)},
            {"mean_action", score(ev.mean_action)},
            {"hold_state", score(ev.hold_state)},
            {"nearest_demo", score(ev.nearest_demo)},
            {"object_rmse_m", ev.object_rmse_m},
            {"object_rmse_m_mean", ev.object_rmse_m_mean},
            {"object_rmse_m_start", ev.object_rmse_m_start},
            {"object_rmse_m_start_mean", ev.object_rmse_m_start_mean},
        };
        WLA3_RETURN_IF_ERROR(WriteFileAtomic(dir + "/eval.json", j.dump()));
        ctx.reporter->Log("gpm_post: open-loop evaluation " + j.dump());
        out << ", \"eval_mse\": " << JsonValue(ev.policy.mse)
            << ", \"eval_mse_mean_action\": " << JsonValue(ev.mean_action.mse)
            << ", \"eval_joint_rmse_rad\": " << JsonValue(ev.policy.joint_rmse_rad)
            << ", \"eval_joint_rmse_rad_hold_state\": " << JsonValue(ev.hold_state.joint_rmse_rad)
            << ", \"eval_joint_rmse_rad_nearest_demo\": "
            << JsonValue(ev.nearest_demo.joint_rmse_rad);
      } else {
        ctx.reporter->Log("gpm_post: no held-out demos to evaluate (" + test.status().ToString() +
                          ")");
      }
    }
    out << ", \"checkpoint\": \"" << r.final_checkpoint << "\"}";
    return out.str();
  }
};

}  // namespace

std::unique_ptr<Stage> MakeGpmPostStage() { return std::make_unique<GpmPostStage>(); }

}  // namespace wla3::stages
