// The schemas of the stages around the models: record, eval and the regress check
// (docs/job-spec.md). Their order in AllStageSchemas is MakeSchemas' (stage_schemas.cc).
#include "schema_builders.h"

namespace wla3::jobs::schema {

// Scripted-expert data recording in the G1 simulator (docs/job-spec.md "record",
// core/stages/include/wla3/stages/record_stage.h).
void AddRecordSchema(std::vector<StageSchema>* all) {
  StageSchema r;
  r.kind = "record";
  r.description =
      "Scripted-expert episodes of the G1 tabletop to HDF5 in the stage's artifact folder "
      "(wla3-g1sim record per family x task x setting, shared round-robin among the ranks); "
      "later stages read them with data: ../<i>-record.";
  r.step_unit = "episode";
  r.ranks_share_work = true;
  r.default_world_min = 1;
  r.default_world_max = 24;
  r.options = {
      Text("families", "g1,human,umi",
           "Comma-separated embodiment families (g1, human, umi) or all."),
      Text("tasks", "all",
           "Comma-separated tasks (eraser, charger, pencil_case, stapler, book, trash) or all."),
      Text("settings", "standard",
           "Comma-separated settings (standard, spatial, illumination, background) or all."),
      Int("episodes", 3, 1, 100000, "episodes", "Episodes per family, task and setting.",
          {{"small", int64_t{8}}, {"paper", int64_t{50}}}),
      Text("family_episodes", "",
           "Episodes per task and setting for the families named, as g1=N,human=N,umi=N; "
           "families not named record `episodes`."),
      Text("partial_episodes", "",
           "Partial recordings per task and setting for the families named, as "
           "g1=N,human=N,umi=N: the first partial_steps steps of a demonstration, on the N "
           "scene seeds after the family's whole episodes, marked partial (the policy stages "
           "train on them although they do not reach the goal)."),
      Int("partial_steps", 110, 1, 100000, "steps",
          "Steps of each partial recording (reach and grasp end near step 110)."),
      Int("seed", 0, 0, 1000000000, "", "First scene seed; episode i uses seed + i."),
      Int("image_size", 32, 8, 2048, "px", "Camera width and height.",
          {{"small", int64_t{64}}, {"paper", int64_t{128}}}),
      Int("max_steps", 450, 1, 100000, "steps", "Control-step bound per episode."),
      Float("episode_timeout_s", 300, 1, 36000, "s", "Wall-clock bound per episode."),
  };
  all->push_back(std::move(r));
}

// Closed-loop evaluation in the G1 simulator over DDS (docs/job-spec.md "eval",
// core/stages/include/wla3/stages/eval_stage.h).
void AddEvalSchema(std::vector<StageSchema>* all) {
  OptionSchema policy;
  policy.name = "policy";
  policy.type = OptionType::kEnum;
  policy.default_value = std::string("gpm");
  policy.choices = {"gpm", "zero", "expert"};
  policy.description =
      "What answers the robots: gpm (wla3-policy --checkpoint), zero (the zero-compute "
      "transport yardstick, no model) or expert (the scripted expert, an oracle).";
  OptionSchema rtc;
  rtc.name = "rtc";
  rtc.type = OptionType::kBool;
  rtc.default_value = false;
  rtc.description = "Real-time chunking in the policy service (wla3-policy --rtc on).";
  StageSchema e;
  e.kind = "eval";
  e.description =
      "Closed-loop evaluation: N seeded episodes per task x setting through the DDS loop "
      "(wla3-policy and wla3-g1sim run per rank, cells shared round-robin). Writes "
      "report.json, report.md and report.png (success per task, per setting, macro-average) "
      "and rollout videos (videos/).";
  e.step_unit = "episode";
  e.ranks_share_work = true;
  e.default_world_min = 1;
  e.default_world_max = 24;
  e.options = {
      policy,
      Path("checkpoint", "../4-gpm_post/gpm_post.ckpt",
           "The gpm_post (or gpm_mid) checkpoint served with policy gpm. Relative paths are "
           "relative to the stage's artifact folder."),
      Text("tasks", "all",
           "Comma-separated tasks (eraser, charger, pencil_case, stapler, "
           "book, trash) or all."),
      Text("settings", "all",
           "Comma-separated settings (standard, spatial, illumination, "
           "background) or all."),
      Int("episodes", 2, 1, 10000, "episodes", "Seeded episodes per task and setting.",
          {{"small", int64_t{5}}, {"paper", int64_t{50}}}),
      Int("seed", 1000, 0, 1000000000, "", "First scene seed; episode i uses seed + i."),
      Int("fit_episodes", 0, 0, 10000, "episodes",
          "Also run this many standard-setting episodes per task on the training seeds "
          "fit_seed.. and report that fit beside the unseen seeds; 0: none."),
      Int("fit_seed", 0, 0, 1000000000, "",
          "First training seed of the fit episodes (the record stage's first seed)."),
      Path("select_from", "",
           "Checkpoint selection: a folder of step-<N>/ checkpoints (gpm_post's "
           "checkpoints/); each, and `checkpoint` itself, runs select_episodes "
           "standard-setting episodes per task on the validation seeds select_seed.., and the "
           "best is evaluated (the later one on a tie). Empty: no selection."),
      Int("select_episodes", 3, 1, 10000, "episodes",
          "Validation episodes per task and candidate checkpoint."),
      Int("select_seed", 500, 0, 1000000000, "",
          "First validation seed: scene seeds of the training distribution that were not "
          "recorded for training and are not evaluation or fit seeds (refused if they "
          "overlap those)."),
      Int("flow_steps", 10, 1, 1000, "steps", "Euler steps per chunk."),
      Float("noise_scale", 1, 0, 2, "",
            "Scale of the flow's initial noise (wla3-policy --noise-scale): 1 samples as "
            "trained, below 1 nearer the flow's mode, 0 a deterministic chunk; policy gpm."),
      rtc,
      Int("max_steps", 450, 1, 100000, "steps", "Control-step bound per episode."),
      Float("episode_timeout_s", 120, 1, 36000, "s", "Wall-clock bound per episode."),
      Float("rate_hz", 0, 0, 1000, "Hz",
            "Pace of the simulated robot; 0 runs as fast as chunks arrive."),
      Flag("lockstep", false,
           "The simulated robot applies every chunk exactly lockstep_latency_steps after "
           "requesting it (waiting there for it), so that episodes depend on the policy's "
           "answers alone, not on its speed or the machine's load: a repeatable evaluation. "
           "Needs rate_hz 0."),
      Int("lockstep_latency_steps", 1, 0, 29, "steps",
          "Simulated latency of a chunk in lockstep; 1: a 30 Hz robot whose policy answers "
          "within one control period."),
      Float("refill", 0.5, 0, 1, "",
            "The robot asks for a new chunk once fewer than refill x the chunk's length "
            "actions remain queued: 0.5 executes about half of each 30-step chunk, 1 asks at "
            "every step (receding horizon); 0 only when the queue is empty."),
      Blend(),
      Int("image_size", 64, 8, 2048, "px",
          "Camera width and height of the simulated robot (the policy resizes frames to its "
          "checkpoint's size)."),
      Int("videos", 1, 0, 10000, "episodes",
          "Rollout videos: the first N unseen-seed episodes of each task x setting are also "
          "written as H.264 MP4 (a third-person view beside the policy's head camera) to "
          "videos/<task>_<setting>_<seed>.mp4, linked from report.md and the dashboard; "
          "0: none. They change nothing in the episodes."),
      Text("takeover_steps", "",
           "DAgger data: comma-separated control steps (e.g. 30,60,90). In the fit cells "
           "(training seeds), at each listed step the episode reaches, the scripted expert "
           "finishes a copy of the episode from the state the policy reached; the recordings "
           "go to takeover/, a data folder for a later gpm_post (docs/gpm.md \"DAgger\"). "
           "Needs lockstep and fit_episodes; empty: none."),
      Int("policy_timeout_ms", 30000, 1000, 3600000, "ms",
          "A robot that gets no usable chunk for this long ends its cell (the rest fail)."),
      Int("start_timeout_ms", 120000, 1000, 3600000, "ms",
          "Bound on the policy service's start (checkpoint load, DDS)."),
      Int("gather_timeout_ms", 3600000, 1000, 86400000, "ms",
          "How long rank 0 waits for the other ranks' episodes."),
  };
  all->push_back(std::move(e));
}

// The synthetic regression through the shared data-parallel training loop
// (docs/collective.md: dataset, losses, elastic policy).
void AddRegressSchema(std::vector<StageSchema>* all) {
  StageSchema r;
  r.kind = "regress";
  r.description =
      "Fits a small MLP to the documented synthetic dataset generated from the job's seed, "
      "data parallel through the same training loop as the paper's stages (gradient "
      "allreduce, global masked losses, EMA normalisers, parameter-hash checks, elastic "
      "membership).";
  r.step_unit = "step";
  r.default_world_min = 1;
  r.default_world_max = 8;
  r.options = {
      Int("steps", 50, 1, 10000000, "steps", "Global batches to train."),
      Int("global_batch", 64, 1, 1048576, "samples",
          "Samples per global batch, split over the ranks; independent of the world size."),
      Int("hidden", 32, 1, 4096, "units", "Width of the MLP's two hidden layers."),
      Int("dataset_size", 4096, 1, 100000000, "samples", "Size of the synthetic dataset."),
      Float("learning_rate", 3e-3, 1e-8, 10.0, "", "AdamW learning rate."),
      Float("ema_rho", 0.9, 0.0, 0.999999, "", "EMA factor of the per-branch loss normalisers."),
      Int("hash_every", 10, 1, 1000000, "steps", "Steps between parameter-hash comparisons."),
      MaxSkippedStepsOption(),
      Int("min_world", 1, 1, 1024, "workers",
          "Fewest members training may continue with after a loss."),
      Int("lease_ms", 1500, 200, 600000, "ms", "Liveliness lease of a training member."),
      Int("timeout_ms", 10000, 100, 3600000, "ms", "Bound of every collective wait."),
      Int("threads", 0, 0, 256, "threads", "Intra-op threads; 0 keeps the default."),
      Choice("overlap_exchange", "auto", {"auto", "on", "off"},
             "Gradient buckets exchanged during the backward pass; auto: between hosts only."),
      Int("bucket_floats", 1048576, 1, 1073741824, "floats", "Gradient allreduce bucket size."),
  };
  for (OptionSchema& o : TraceOptions()) r.options.push_back(std::move(o));
  all->push_back(std::move(r));
}

}  // namespace wla3::jobs::schema
