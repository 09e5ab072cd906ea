// The schemas of the model stages: WLAM, annotate, probe, LAC-WM, GPM mid- and post-training
// (docs/job-spec.md). Their order in AllStageSchemas is MakeSchemas' (stage_schemas.cc).
#include "schema_builders.h"

namespace wla3::jobs::schema {

namespace {

// The probe's test split, read by the probe and by WLAM pre-training's holdout
// (core/stages probe_split.h).
OptionSchema TestSeedModOption() {
  return Int("test_seed_mod", 3, 2, 1000, "",
             "The probe's split by scene seed: test when seed % m == m - 1, validation when "
             "seed % m == m - 2 (m >= 3), training otherwise.");
}

}  // namespace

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
      Int("h_min", 1, 1, 16, "steps",
          "Smallest endpoint offset h of a training transition; h is drawn per sample, "
          "uniform in h_min..h_max (annotation runs at h = 1)."),
      Int("h_max", 2, 1, 16, "steps",
          "Largest endpoint offset; the DIS flow targets are cached at this offset only. "
          "At least h_min."),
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
      Flag("probe_holdout", true,
           "Leave the probe's test episodes (test_seed_mod) out of pre-training, so a probe "
           "of this WLAM is scored on episodes it never saw; false: train on every episode "
           "(a WLAM that only annotates for a policy)."),
      TestSeedModOption(),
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
  w.check = [](const StageOptions& o) -> std::string {
    if (o.GetInt("h_max") < o.GetInt("h_min"))
      return "h_max " + std::to_string(o.GetInt("h_max")) + " is below h_min " +
             std::to_string(o.GetInt("h_min")) + " (rule: h_min <= h_max)";
    return ScheduleProblem(o);
  };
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
      TestSeedModOption(),
      Choice("split", "test", {"test", "validation"},
             "Where the probes are scored: the test episodes, or the validation episodes "
             "with the classifiers trained on the training episodes alone (the test "
             "episodes unread), for design choices."),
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
  p.check = [](const StageOptions& o) -> std::string {
    if (o.GetString("split") != "validation" || o.GetInt("test_seed_mod") >= 3) return "";
    return "split validation needs test_seed_mod >= 3 (got " +
           std::to_string(o.GetInt("test_seed_mod")) + "): with 2 there is no validation seed";
  };
  all->push_back(std::move(p));
}

// LAC-WM pre-training and GPM mid- and post-training (docs/gpm.md, docs/job-spec.md).
// Long by design: a table, one entry per option of the three stages.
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
  l.check = ScheduleProblem;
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
                  Float("augment_brightness", 0.0, 0.0, 1.0, "",
                        "Brightness jitter of each training sample's frames: one gain in "
                        "[1-b, 1+b] for every channel and camera (hues kept), after "
                        "augment_colour; 0: none."),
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
  m.check = ScheduleProblem;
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
  p.check = ScheduleProblem;
  all->push_back(std::move(p));
}

}  // namespace wla3::jobs::schema
