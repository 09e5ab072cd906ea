#include "wla3/jobs/stage_schema.h"

#include <cmath>
#include <regex>
#include <sstream>

#include <nlohmann/json.hpp>

#include "wla3/common/check.h"

namespace wla3::jobs {
namespace {

OptionSchema Int(std::string name, int64_t def, double min, double max, std::string unit,
                 std::string description, std::map<std::string, OptionValue> presets = {}) {
  OptionSchema o;
  o.name = std::move(name);
  o.type = OptionType::kInt;
  o.default_value = def;
  o.preset_defaults = std::move(presets);
  o.min = min;
  o.max = max;
  o.unit = std::move(unit);
  o.description = std::move(description);
  return o;
}

OptionSchema Float(std::string name, double def, double min, double max, std::string unit,
                   std::string description) {
  OptionSchema o;
  o.name = std::move(name);
  o.type = OptionType::kFloat;
  o.default_value = def;
  o.min = min;
  o.max = max;
  o.unit = std::move(unit);
  o.description = std::move(description);
  return o;
}

OptionSchema Text(std::string name, std::string def, std::string description) {
  OptionSchema o;
  o.name = std::move(name);
  o.type = OptionType::kString;
  o.default_value = std::move(def);
  o.description = std::move(description);
  return o;
}

// A file or folder the stage reads or writes: confined to the job's artifacts and the
// data roots (jobs/path_rules.h), a comma-separated list where the stage takes several.
OptionSchema Path(std::string name, std::string def, std::string description) {
  OptionSchema o = Text(std::move(name), std::move(def), std::move(description));
  o.path = true;
  return o;
}

// `head_crop` of lacwm and gpm_mid: empty, or four fractions (models/frame_crop.h; the
// stage checks their order).
OptionSchema HeadCrop(std::string description) {
  OptionSchema o = Text("head_crop", "", std::move(description));
  const std::string f = R"(\s*(0(\.\d*)?|1(\.0*)?|\.\d+)\s*)";
  o.pattern = "(" + f + "," + f + "," + f + "," + f + ")?";
  o.form = "empty, or left,top,right,bottom fractions in [0, 1]";
  return o;
}

// `blend` of eval: how the robot merges a new chunk's actions for steps already queued
// (g1sim/action_queue.h MakeBlendRule).
OptionSchema Blend() {
  OptionSchema o = Text("blend", "latest",
                        "How a new chunk's actions for steps already queued combine with the "
                        "queued ones: latest (replace) or average (the mean of the two, a "
                        "temporal ensemble that weights newer chunks more).");
  o.pattern = "latest|average";
  o.form = "latest or average";
  return o;
}

OptionSchema Flag(std::string name, bool def, std::string description) {
  OptionSchema o;
  o.name = std::move(name);
  o.type = OptionType::kBool;
  o.default_value = def;
  o.description = std::move(description);
  return o;
}

OptionSchema Choice(std::string name, std::string def, std::vector<std::string> choices,
                    std::string description, std::map<std::string, OptionValue> presets = {}) {
  OptionSchema o;
  o.name = std::move(name);
  o.type = OptionType::kEnum;
  o.default_value = std::move(def);
  o.choices = std::move(choices);
  o.preset_defaults = std::move(presets);
  o.description = std::move(description);
  return o;
}

// The learning-rate schedule of a training stage (TrainingLoopOptions::schedule):
// learning_rate is the peak of the cosine schedule. Constant by default, as the stages'
// tests and recorded results were made.
std::vector<OptionSchema> ScheduleOptions() {
  return {
      Choice("lr_schedule", "constant", {"constant", "cosine"},
             "Learning-rate schedule: constant (learning_rate throughout) or cosine (linear "
             "warm-up over warmup_steps to learning_rate, then cosine annealing to "
             "min_learning_rate at the last step)."),
      Int("warmup_steps", 0, 0, 10000000, "steps",
          "Linear warm-up of the cosine schedule; must be below steps."),
      Float("min_learning_rate", 0.0, 0.0, 1.0, "",
            "Learning rate at the end of the cosine schedule; at most learning_rate."),
  };
}

// When a training stage gives up on a diverged model (TrainingLoopOptions::max_skipped_steps).
OptionSchema MaxSkippedStepsOption() {
  return Int("max_skipped_steps", 10, 0, 100000000, "steps",
             "The stage fails as diverged when more consecutive steps than this are skipped "
             "for a non-finite gradient, or when no step updated the model; 0: at the "
             "first skipped step.");
}

// The metric history's sampling (stages/metrics_log.h).
OptionSchema MetricsEveryOption() {
  return Int("metrics_every", 1, 0, 1000000, "steps",
             "Rank 0 appends a row of losses, EMA, learning rate, gradient norm and timings "
             "to metrics.jsonl every this many steps, and at the last step; 0: no "
             "metrics.jsonl (the coordinator's history from progress reports stays).");
}

// A timeline of the first steps per rank (stages/step_trace.h).
std::vector<OptionSchema> TraceOptions() {
  return {Flag("trace", false,
               "Write a Chrome trace per rank (rank-<r>/trace.json; open it in Perfetto or "
               "chrome://tracing): forward, loss sync, backward, each gradient bucket's "
               "exchange and the optimiser of the first trace_steps steps of the attempt."),
          Int("trace_steps", 100, 1, 100000, "steps", "Steps the trace covers.")};
}

// WLAM pre-training, annotation and probe (docs/wlam.md, docs/job-spec.md).
void AddWlamSchemas(std::vector<StageSchema>* all) {
  const std::string paths = " Relative paths are relative to the stage's artifact folder.";
  StageSchema w;
  w.kind = "wlam";
  w.description =
      "WLAM pre-training (paper 3.1, Appendix A): transition encoder over endpoint camera "
      "views, embodiment state and profile to g and z (32-D), decoder reconstructing pixels, "
      "DIS flow, depth and state; cross-modal transition dropout, overlap consistency, "
      "beta-KL. Data-parallel. Writes wlam.ckpt.";
  w.step_unit = "step";
  w.default_world_min = 1;
  w.default_world_max = 8;
  w.options = {
      Path("data", "episodes", "Folder of recorded episodes (*.h5)." + paths),
      Choice("model", "tiny", {"tiny", "small", "paper"},
             "Model widths (g): tiny 64, small 256, paper 1024.",
             {{"small", std::string("small")}, {"paper", std::string("paper")}}),
      Choice("inputs", "full", {"primary", "cameras", "full"},
             "Streams used (ablations): primary view only, every camera without state, or "
             "every camera and the state."),
      Flag("dropout", true, "Cross-modal transition dropout."),
      Float("dropout_p", 0.5, 0.0, 1.0, "",
            "Per-stream drop probability (one stream is always kept)."),
      Flag("overlap", true, "Overlap consistency between windows delta apart (when h > 1)."),
      Flag("normalise", false,
           "Divide each reconstruction branch by the EMA of its global value (KL and overlap "
           "keep their raw weights)."),
      Int("h", 2, 1, 16, "steps", "Endpoint offset of training transitions."),
      Int("steps", 200, 1, 10000000, "steps", "Optimiser steps.",
          {{"small", int64_t{1200}}, {"paper", int64_t{200000}}}),
      Int("global_batch", 16, 1, 65536, "transitions", "Transitions per global batch.",
          {{"small", int64_t{32}}, {"paper", int64_t{512}}}),
      Float("learning_rate", 1e-3, 1e-7, 1.0, "",
            "AdamW learning rate (the peak with lr_schedule cosine)."),
      Float("weight_decay", 0.01, 0.0, 1.0, "", "AdamW decoupled weight decay."),
      Float("lambda_pixel", 1.0, 0.0, 1e6, "", "Weight of the pixel term."),
      Float("lambda_flow", 0.1, 0.0, 1e6, "", "Weight of the optical-flow term."),
      Float("lambda_flow_patch", 1.0, 0.0, 1e6, "",
            "Weight of the patch-mean optical-flow term (in units of its spread)."),
      Float("lambda_depth", 1.0, 0.0, 1e6, "", "Weight of the depth term."),
      Float("lambda_state", 1.0, 0.0, 1e6, "", "Weight of the state term."),
      Float("lambda_overlap", 0.1, 0.0, 1e6, "", "Weight of overlap consistency."),
      Float("beta", 1e-4, 0.0, 1e6, "", "Weight of the KL term."),
      Int("max_episodes", 0, 0, 100000000, "episodes", "Use at most this many episodes; 0: all."),
      Int("hash_every", 10, 1, 1000000, "steps", "Steps between parameter-hash comparisons."),
      MaxSkippedStepsOption(),
      MetricsEveryOption(),
      Int("timeout_ms", 60000, 100, 3600000, "ms", "Bound of every collective wait."),
      Int("lease_ms", 3000, 100, 600000, "ms", "Liveliness lease of a training peer."),
      Int("min_world", 0, 0, 1024, "workers",
          "Fewest members to go on with; 0: the assigned world."),
      Choice("overlap_exchange", "auto", {"auto", "on", "off"},
             "Gradient buckets exchanged during the backward pass; auto: between hosts only."),
  };
  for (OptionSchema& o : ScheduleOptions()) w.options.push_back(std::move(o));
  for (OptionSchema& o : TraceOptions()) w.options.push_back(std::move(o));
  all->push_back(std::move(w));

  StageSchema a;
  a.kind = "annotate";
  a.description =
      "Frozen WLAM over every episode with h = 1 and no dropout: per-step z_bar (32-D) and g, "
      "and the SLA target c_seg (mean of g over the segment). Writes <episode>.wlam files "
      "and index.json.";
  a.step_unit = "episode";
  a.ranks_share_work = true;
  a.default_world_min = 1;
  a.default_world_max = 8;
  a.options = {
      Path("data", "episodes", "Folder of recorded episodes (*.h5)." + paths),
      Path("checkpoint", "../0-wlam/wlam.ckpt",
           "WLAM checkpoint (the wlam stage's wlam.ckpt)." + paths),
      Int("segment", 30, 1, 100000, "steps", "Segment length T of c_seg."),
      Int("batch", 64, 1, 65536, "transitions", "Transitions per encoder batch."),
      Int("max_episodes", 0, 0, 100000000, "episodes",
          "Annotate at most this many episodes; 0: all."),
  };
  all->push_back(std::move(a));

  StageSchema p;
  p.kind = "probe";
  p.description =
      "Latent-action probes (LARYBench protocol): linear top-1 on primitive classes for a "
      "human and a robot composite, control-regression MSE on standardised native actions, "
      "human<->robot transfer; baselines chance, random-init WLAM, pixel difference. Writes "
      "probe.md and probe.json.";
  p.step_unit = "feature";
  p.default_world_min = 1;
  p.default_world_max = 1;
  p.options = {
      Path("data", "episodes", "Folder of recorded episodes (*.h5)." + paths),
      Path("annotations", "../1-annotate", "The annotate stage's folder." + paths),
      Path("checkpoint", "../0-wlam/wlam.ckpt",
           "The WLAM checkpoint (architecture and state statistics)." + paths),
      Int("test_seed_mod", 3, 2, 1000, "", "An episode is a test episode when seed % m == m - 1."),
      Int("random_seed", 12345, 0, 1000000000, "", "Seed of the random-init WLAM baseline."),
      Int("iterations", 300, 1, 100000, "iterations",
          "Full-batch Adam iterations of each classifier."),
      Float("probe_learning_rate", 0.05, 1e-6, 10.0, "", "Classifier learning rate."),
      Flag("ridge_select", true,
           "Choose the regression's ridge penalty per feature by 3-fold validation over "
           "training episodes (1e-4 ... 1e3 per sample); false: use `ridge`."),
      Float("ridge", 1e-3, 0.0, 1e6, "",
            "Ridge penalty per training sample of the regression when ridge_select is false."),
      Int("max_episodes", 0, 0, 100000000, "episodes", "Use at most this many episodes; 0: all."),
      Int("matched_width", 32, 0, 4096, "dims",
          "Also evaluate every wider feature on its top principal directions at this width "
          "(z_bar's is 32); 0: only the native widths."),
  };
  all->push_back(std::move(p));
}

// LAC-WM pre-training and GPM mid- and post-training (docs/gpm.md, docs/job-spec.md).
void AddGpmSchemas(std::vector<StageSchema>* all) {
  const std::string paths = " Relative paths are relative to the stage's artifact folder.";
  // Options every training stage of this family reads (stage_training.cc).
  auto training = [&](int64_t steps, int64_t small_steps, int64_t batch, int64_t small_batch,
                      double lr) {
    std::vector<OptionSchema> out{
        Int("steps", steps, 1, 10000000, "steps", "Optimiser steps.", {{"small", small_steps}}),
        Int("global_batch", batch, 1, 65536, "samples", "Samples per global batch.",
            {{"small", small_batch}}),
        Float("learning_rate", lr, 1e-7, 1.0, "",
              "AdamW learning rate (the peak with lr_schedule cosine)."),
        Float("weight_decay", 0.01, 0.0, 1.0, "", "AdamW decoupled weight decay."),
        Int("max_episodes", 0, 0, 100000000, "episodes", "Use at most this many episodes; 0: all."),
        Int("test_seed_mod", 5, 0, 1000, "",
            "An episode is held out when seed % m == m - 1 (never trained on); 0: none."),
        Int("hash_every", 10, 1, 1000000, "steps", "Steps between parameter-hash comparisons."),
        MaxSkippedStepsOption(),
        MetricsEveryOption(),
        Int("timeout_ms", 60000, 100, 3600000, "ms", "Bound of every collective wait."),
        Int("lease_ms", 3000, 100, 600000, "ms", "Liveliness lease of a training peer."),
        Int("min_world", 0, 0, 1024, "workers",
            "Fewest members to go on with; 0: the assigned world."),
        Choice("overlap_exchange", "auto", {"auto", "on", "off"},
               "Gradient buckets exchanged during the backward pass; auto: between hosts only."),
    };
    for (OptionSchema& o : ScheduleOptions()) out.push_back(std::move(o));
    for (OptionSchema& o : TraceOptions()) out.push_back(std::move(o));
    return out;
  };
  auto append = [](StageSchema* s, std::vector<OptionSchema> more) {
    for (OptionSchema& o : more) s->options.push_back(std::move(o));
  };
  const std::vector<std::string> models = {"tiny", "small"};
  const std::map<std::string, OptionValue> small_model = {{"small", std::string("small")}};

  StageSchema l;
  l.kind = "lacwm";
  l.description =
      "LAC-WM pre-training (paper 3.2, Appendix B): conditional flow matching of future "
      "frozen visual features over H_v steps given the current frame, the instruction and "
      "the WLAM latent chunk, the two conditions dropped independently (four modes); "
      "velocity MSE + lambda_temporal temporal difference. Writes lacwm.ckpt and "
      "lacwm_eval.json (held-out future-feature error per conditioning mode).";
  l.step_unit = "step";
  l.default_world_min = 1;
  l.default_world_max = 8;
  l.options = {
      Path("data", "episodes", "Folder of recorded episodes (*.h5)." + paths),
      Path("annotations", "../1-annotate", "The annotate stage's folder (<episode>.wlam)." + paths),
      Choice("model", "tiny", models, "Widths: tiny dim 64, 2 layers; small dim 128, 4 layers.",
             small_model),
      Int("horizon", 4, 2, 64, "steps", "H_v: future frames predicted."),
      Float("p_drop_language", 0.3, 0.0, 1.0, "", "Probability of dropping the instruction."),
      Float("p_drop_latent", 0.3, 0.0, 1.0, "", "Probability of dropping the latent chunk."),
      Float("lambda_temporal", 0.5, 0.0, 1e6, "", "Weight of the temporal-difference term."),
      Int("image_size", 0, 0, 512, "px",
          "Frames are resized to this square size (a multiple of the 8 px patch); 0: 32."),
      HeadCrop("The part of the head camera's frame that is resized to image_size, as fractions "
               "left,top,right,bottom (\"0.15,0.2,0.85,0.75\"); the wrist cameras are read whole. "
               "Empty: the whole frame. docs/gpm.md \"Head crop\"."),
      Int("eval_stride", 4, 1, 100000, "steps", "Held-out evaluation: every k-th step."),
      Int("eval_flow_steps", 10, 1, 1000, "steps", "Euler steps of held-out sampling."),
  };
  append(&l, training(300, 2000, 16, 32, 1e-3));
  all->push_back(std::move(l));

  auto policy = [&](StageSchema* s) {
    append(s, {
                  Path("data", "episodes",
                       "Folder of recorded episodes (*.h5), or several, comma-separated "
                       "(\"../0-record,../6-eval/takeover\": demonstrations and expert "
                       "takeovers)." +
                           paths),
                  Path("annotations", "../1-annotate",
                       "The annotate stage's folder (<episode>.wlam)." + paths),
                  Float("ema_rho", 0.99, 0.0, 0.999999, "",
                        "EMA factor rho of the branch-loss normalisers."),
                  Float("lambda_lat", 1.0, 0.0, 1e6, "", "Weight of the normalised latent branch."),
                  Float("lambda_rob", 1.0, 0.0, 1e6, "", "Weight of the normalised robot branch."),
                  Float("lambda_obj", 1.0, 0.0, 1e6, "",
                        "Weight of the normalised object-position branch (models with "
                        "locate_object; others have none)."),
                  Text("family_weights", "",
                       "Share of each batch per embodiment family, as g1=W,human=W,umi=W "
                       "(unnamed families 0; shares are W over the sum of the families with "
                       "episodes); empty: every recorded step equally likely."),
                  Float("takeover_share", -1, -1, 1, "",
                        "Share of each batch drawn from expert takeovers (episodes with "
                        "takeover_step, the eval's takeover_steps: DAgger data), the rest "
                        "from the demonstrations by family_weights; -1: no split, every "
                        "step equally likely."),
                  Flag("train_on_failed", false,
                       "Also train on demonstrations whose recording did not reach its goal "
                       "(truncated or failed); by default they are skipped."),
                  Int("augment_shift", 0, 0, 256, "px",
                      "Random shift of each training frame, per sample and camera, up to this "
                      "many pixels along each axis at the model's image size (edges repeat); "
                      "0: none."),
                  Float("augment_colour", 0.0, 0.0, 1.0, "",
                        "Colour jitter of each training sample's frames: per-channel gain in "
                        "[1-c, 1+c] and brightness in [-c/2, c/2]; 0: none."),
              });
  };
  StageSchema m;
  m.kind = "gpm_mid";
  m.description =
      "Generalist policy mid-training (paper 3.2, Appendix B): VLM over cameras, instruction "
      "and semantic query, SLA head, LARA Perceiver flow-matching expert over 30x64 chunks "
      "[z_bar ; a_rob] with the frozen LAC-WM context; masked branch losses with per-branch "
      "EMA normalisation from global sums. Variants: baseline, lacwm, lara, full. Writes "
      "gpm_mid.ckpt.";
  m.step_unit = "step";
  m.default_world_min = 1;
  m.default_world_max = 8;
  m.options = {
      Choice("variant", "full", {"baseline", "lacwm", "lara", "full"},
             "Cumulative ablation: baseline (VLM + flow expert, robot actions only), + LAC-WM, "
             "+ LARA latent branch, + SLA (full)."),
      Choice("model", "tiny", models, "Widths: tiny dims 64; small dims 128.", small_model),
      Path("lacwm", "../2-lacwm/lacwm.ckpt",
           "The lacwm stage's checkpoint (unused by baseline)." + paths),
      Float("lambda_sem", 0.1, 0.0, 1e6, "", "Weight of the SLA loss L_sem."),
      Int("image_size", 0, 0, 512, "px",
          "Frames are resized to this square size (a multiple of patch); 0: the "
          "lacwm checkpoint's (baseline: 32). With LAC-WM it must equal the checkpoint's."),
      HeadCrop("The part of the head camera's frame that is resized to image_size, as fractions "
               "left,top,right,bottom (\"0.15,0.2,0.85,0.75\"); the wrist cameras are read whole. "
               "Empty: the whole frame. docs/gpm.md \"Head crop\"; with LAC-WM it must equal the "
               "checkpoint's, and empty "
               "follows it. gpm_post and the policy service take it from the checkpoint."),
      Int("patch", 8, 1, 64, "px",
          "Side of the VLM's patch tokens; image_size must be a multiple (64 px frames with "
          "16 px patches give the token count of 32 px with 8 px)."),
      Int("stem_stride", 1, 1, 2, "",
          "Stride of the keypoint stem's first convolution; 2 reads every pixel of a 64 px "
          "frame at the cost of a 32 px one (docs/gpm.md)."),
      Int("keypoints", 0, 0, 64, "",
          "Keypoints per camera of a convolutional stem with spatial softmax, fed to the VLM "
          "as one token per camera beside the patch tokens (docs/gpm.md); 0: patches only. "
          "gpm_post and the policy service take it from the checkpoint."),
      Flag("relative_actions", false,
           "Predict the arm joints (UMI: the tool position) as changes from the state the "
           "chunk is requested at, standardised by the statistics of those changes; gripper "
           "widths stay absolute (docs/gpm.md). gpm_post and the policy service take it "
           "from the checkpoint."),
      Flag("locate_object", false,
           "Train an auxiliary head that regresses the object's world position from the "
           "VLM's head keypoint token (branch obj, weight lambda_obj), on recordings that "
           "carry object/position; needs keypoints > 0. The policy never reads the head "
           "(docs/gpm.md). gpm_post takes it from the checkpoint."),
      Flag("locate_at_rest", false,
           "locate_object trains only on steps where the object still rests where the "
           "episode found it (within 1 cm): the steps the reach depends on. Needs "
           "locate_object. gpm_post takes it from the checkpoint."),
  };
  policy(&m);
  append(&m, training(300, 2000, 16, 32, 1e-3));
  all->push_back(std::move(m));

  StageSchema p;
  p.kind = "gpm_post";
  p.description =
      "Generalist policy post-training: the gpm_mid model without semantic query, SLA head "
      "and L_sem, on task demos (human demos latent-only). Writes gpm_post.ckpt (the "
      "policy service's checkpoint) and eval.json (open-loop robot-action MSE on held-out "
      "demos vs the mean action).";
  p.step_unit = "step";
  p.default_world_min = 1;
  p.default_world_max = 8;
  p.options = {
      Path("init", "../3-gpm_mid/gpm_mid.ckpt", "The gpm_mid checkpoint to start from." + paths),
      Text("tasks", "", "Comma-separated task names to train on; empty: every task."),
      Int("eval_stride", 10, 1, 100000, "steps", "Open-loop evaluation: every k-th step."),
      Int("eval_flow_steps", 10, 1, 1000, "steps", "Euler steps of evaluation chunks."),
      Int("eval_seed", 7, 0, 1000000000, "", "Seed of the evaluation noise."),
  };
  policy(&p);
  append(&p, training(200, 1000, 16, 32, 5e-4));
  all->push_back(std::move(p));
}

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

std::vector<StageSchema> MakeSchemas() {
  std::vector<StageSchema> all;

  StageSchema doctor;
  doctor.kind = "doctor";
  doctor.description =
      "Cluster check: every assigned worker measures its GEMM throughput (Eigen) and its "
      "DDS round-trip latency and bandwidth to the coordinator. Result: one row per worker.";
  doctor.step_unit = "round";
  doctor.default_world_min = 1;
  doctor.default_world_max = 64;
  doctor.options = {
      Int("rounds", 3, 1, 100000, "rounds",
          "Measurement rounds; each is one progress step and one checkpoint.",
          {{"small", int64_t{10}}, {"paper", int64_t{10}}}),
      Int("gemm_n", 256, 16, 4096, "elements",
          "Side of the square float matrices multiplied (n x n times n x n).",
          {{"small", int64_t{512}}, {"paper", int64_t{1024}}}),
      Int("gemm_repeats", 3, 1, 1000, "multiplications",
          "Multiplications per round; the best one counts."),
      Int("threads", 0, 0, 256, "threads",
          "Threads for the GEMM; 0 uses every core of the worker."),
      Int("ping_count", 20, 1, 100000, "messages",
          "Small echo requests per round for the round-trip latency."),
      Int("payload_bytes", 262144, 1024, 67108864, "bytes", "Size of each bandwidth probe message.",
          {{"small", int64_t{1048576}}, {"paper", int64_t{1048576}}}),
      Int("bandwidth_messages", 8, 1, 10000, "messages", "Bandwidth probe messages per round."),
      Int("round_interval_ms", 0, 0, 3600000, "ms",
          "Pause after each round (turns the doctor into a soak test)."),
      Int("timeout_ms", 5000, 100, 600000, "ms", "Bound on each echo round trip."),
      Int("outage_tolerance_ms", 30000, 0, 3600000, "ms",
          "How long a probe that got no reply is retried (a coordinator restarting) "
          "before the stage fails; retried probes are not measured."),
      Float("min_gflops", 0.0, 0.0, 1.0e6, "GFLOP/s",
            "Fail the stage when a worker measures less; 0 disables the check."),
  };
  all.push_back(std::move(doctor));
  AddWlamSchemas(&all);
  AddGpmSchemas(&all);
  AddEvalSchema(&all);
  AddRecordSchema(&all);
  AddRegressSchema(&all);
  // The training stages write their per-step history (metrics_every), the eval one row
  // per episode; the worker keeps the others' progress reports instead.
  for (StageSchema& s : all)
    s.writes_metrics_history = s.Find("metrics_every") != nullptr || s.kind == "eval";
  return all;
}

}  // namespace

std::string_view OptionTypeName(OptionType type) {
  switch (type) {
    case OptionType::kInt:
      return "int";
    case OptionType::kFloat:
      return "float";
    case OptionType::kBool:
      return "bool";
    case OptionType::kString:
      return "string";
    case OptionType::kEnum:
      return "enum";
  }
  return "?";
}

std::string OptionValueToString(const OptionValue& v) {
  struct Visitor {
    std::string operator()(int64_t i) const { return std::to_string(i); }
    std::string operator()(double d) const {
      std::ostringstream s;
      s << d;
      return s.str();
    }
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(const std::string& s) const { return s; }
  };
  return std::visit(Visitor{}, v);
}

std::string OptionSchema::Rule() const {
  std::ostringstream s;
  switch (type) {
    case OptionType::kInt:
    case OptionType::kFloat:
      if (min && max) {
        s << OptionValueToString(type == OptionType::kInt ? OptionValue{int64_t(*min)}
                                                          : OptionValue{*min})
          << " <= " << name << " <= "
          << OptionValueToString(type == OptionType::kInt ? OptionValue{int64_t(*max)}
                                                          : OptionValue{*max});
      } else if (min) {
        s << name << " >= " << *min;
      } else if (max) {
        s << name << " <= " << *max;
      } else {
        s << "any " << OptionTypeName(type);
      }
      break;
    case OptionType::kEnum:
      s << "one of:";
      for (size_t i = 0; i < choices.size(); ++i) s << (i ? ", " : " ") << choices[i];
      break;
    case OptionType::kBool:
      s << "true or false";
      break;
    case OptionType::kString:
      s << (pattern.empty() ? "any string" : form);
      break;
  }
  return s.str();
}

const OptionValue& OptionSchema::DefaultFor(std::string_view preset) const {
  auto it = preset_defaults.find(std::string(preset));
  return it == preset_defaults.end() ? default_value : it->second;
}

Status OptionSchema::Check(const OptionValue& v) const {
  double num = 0;
  switch (type) {
    case OptionType::kInt:
      if (!std::holds_alternative<int64_t>(v))
        return Status::InvalidArgument(name + " must be an int");
      num = double(std::get<int64_t>(v));
      break;
    case OptionType::kFloat:
      if (std::holds_alternative<int64_t>(v)) {
        num = double(std::get<int64_t>(v));
      } else if (std::holds_alternative<double>(v)) {
        num = std::get<double>(v);
        if (!std::isfinite(num)) return Status::OutOfRange(name + " must be finite");
      } else {
        return Status::InvalidArgument(name + " must be a float");
      }
      break;
    case OptionType::kBool:
      if (!std::holds_alternative<bool>(v))
        return Status::InvalidArgument(name + " must be true or false");
      return Status::Ok();
    case OptionType::kString:
      if (!std::holds_alternative<std::string>(v))
        return Status::InvalidArgument(name + " must be a string");
      if (!pattern.empty() && !std::regex_match(std::get<std::string>(v), std::regex(pattern)))
        return Status::InvalidArgument("'" + std::get<std::string>(v) +
                                       "' is not allowed (rule: " + Rule() + ")");
      return Status::Ok();
    case OptionType::kEnum: {
      const std::string* s = std::get_if<std::string>(&v);
      if (s == nullptr) return Status::InvalidArgument(name + " must be a string");
      for (const auto& c : choices)
        if (c == *s) return Status::Ok();
      return Status::OutOfRange("'" + *s + "' is not allowed (rule: " + Rule() + ")");
    }
  }
  if ((min && num < *min) || (max && num > *max)) {
    return Status::OutOfRange(OptionValueToString(v) + " is out of range (rule: " + Rule() +
                              (unit.empty() ? "" : ", unit: " + unit) + ")");
  }
  return Status::Ok();
}

const OptionSchema* StageSchema::Find(std::string_view option) const {
  for (const auto& o : options)
    if (o.name == option) return &o;
  return nullptr;
}

const std::vector<StageSchema>& AllStageSchemas() {
  static const std::vector<StageSchema> kSchemas = MakeSchemas();
  return kSchemas;
}

const StageSchema* FindStageSchema(std::string_view kind) {
  for (const auto& s : AllStageSchemas())
    if (s.kind == kind) return &s;
  return nullptr;
}

const std::vector<std::string>& KnownPresets() {
  static const std::vector<std::string> kPresets = {"tiny", "small", "paper"};
  return kPresets;
}

int64_t StageOptions::GetInt(std::string_view name) const {
  auto it = values_.find(std::string(name));
  WLA3_CHECK(it != values_.end()) << "no option " << name;
  const int64_t* v = std::get_if<int64_t>(&it->second);
  WLA3_CHECK(v != nullptr) << "option " << name << " is not an int";
  return *v;
}

double StageOptions::GetFloat(std::string_view name) const {
  auto it = values_.find(std::string(name));
  WLA3_CHECK(it != values_.end()) << "no option " << name;
  if (const int64_t* i = std::get_if<int64_t>(&it->second)) return double(*i);
  const double* v = std::get_if<double>(&it->second);
  WLA3_CHECK(v != nullptr) << "option " << name << " is not a float";
  return *v;
}

bool StageOptions::GetBool(std::string_view name) const {
  auto it = values_.find(std::string(name));
  WLA3_CHECK(it != values_.end()) << "no option " << name;
  const bool* v = std::get_if<bool>(&it->second);
  WLA3_CHECK(v != nullptr) << "option " << name << " is not a bool";
  return *v;
}

const std::string& StageOptions::GetString(std::string_view name) const {
  auto it = values_.find(std::string(name));
  WLA3_CHECK(it != values_.end()) << "no option " << name;
  const std::string* v = std::get_if<std::string>(&it->second);
  WLA3_CHECK(v != nullptr) << "option " << name << " is not a string";
  return *v;
}

std::string StageOptions::ToJson() const {
  nlohmann::json j = nlohmann::json::object();
  // Not a structured binding: clang 14 (the fuzz preset) cannot capture one.
  for (const auto& entry : values_) {
    const std::string& key = entry.first;
    std::visit([&](const auto& x) { j[key] = x; }, entry.second);
  }
  return j.dump();
}

Expected<StageOptions> StageOptions::FromJson(std::string_view json, const StageSchema& schema) {
  nlohmann::json j = nlohmann::json::parse(json, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object()) return Status::InvalidArgument("stage options are not a JSON object");
  StageOptions out;
  for (const auto& o : schema.options) {
    auto it = j.find(o.name);
    if (it == j.end()) {
      out.Set(o.name, o.default_value);
      continue;
    }
    OptionValue v;
    if (it->is_boolean()) {
      v = it->get<bool>();
    } else if (it->is_number_integer()) {
      v = it->get<int64_t>();
    } else if (it->is_number()) {
      v = it->get<double>();
    } else if (it->is_string()) {
      v = it->get<std::string>();
    } else {
      return Status::InvalidArgument("stage " + schema.kind + ": option " + o.name +
                                     " has an unsupported JSON type");
    }
    if (o.type == OptionType::kFloat && std::holds_alternative<int64_t>(v))
      v = double(std::get<int64_t>(v));
    Status s = o.Check(v);
    if (!s.ok()) return s.WithContext("stage " + schema.kind + ": option " + o.name);
    out.Set(o.name, std::move(v));
  }
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (schema.Find(it.key()) == nullptr)
      return Status::InvalidArgument("stage " + schema.kind + ": unknown option " + it.key());
  }
  return out;
}

}  // namespace wla3::jobs
