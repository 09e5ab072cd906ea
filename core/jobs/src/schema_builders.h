// The option builders of the stage schema tables (stage_schemas.cc and the
// stage_schemas_*.cc files, one per family of stages): Int, Float, Text, Path, Flag and
// the options several training stages share. Internal to wla3_jobs.
#pragma once

#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "wla3/jobs/stage_schema.h"

namespace wla3::jobs::schema {

inline OptionSchema Int(std::string name, int64_t def, double min, double max, std::string unit,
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

inline OptionSchema Float(std::string name, double def, double min, double max, std::string unit,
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

inline OptionSchema Text(std::string name, std::string def, std::string description) {
  OptionSchema o;
  o.name = std::move(name);
  o.type = OptionType::kString;
  o.default_value = std::move(def);
  o.description = std::move(description);
  return o;
}

// A file or folder the stage reads or writes: confined to the job's artifacts and the
// data roots (jobs/path_rules.h), a comma-separated list where the stage takes several.
inline OptionSchema Path(std::string name, std::string def, std::string description) {
  OptionSchema o = Text(std::move(name), std::move(def), std::move(description));
  o.path = true;
  return o;
}

// `head_crop` of lacwm and gpm_mid: empty, or four fractions (models/frame_crop.h; the
// stage checks their order).
inline OptionSchema HeadCrop(std::string description) {
  OptionSchema o = Text("head_crop", "", std::move(description));
  const std::string f = R"(\s*(0(\.\d*)?|1(\.0*)?|\.\d+)\s*)";
  o.pattern = "(" + f + "," + f + "," + f + "," + f + ")?";
  o.form = "empty, or left,top,right,bottom fractions in [0, 1]";
  return o;
}

// `blend` of eval: how the robot merges a new chunk's actions for steps already queued
// (g1sim/action_queue.h MakeBlendRule).
inline OptionSchema Blend() {
  OptionSchema o = Text("blend", "latest",
                        "How a new chunk's actions for steps already queued combine with the "
                        "queued ones: latest (replace) or average (the mean of the two, a "
                        "temporal ensemble that weights newer chunks more).");
  o.pattern = "latest|average";
  o.form = "latest or average";
  return o;
}

inline OptionSchema Flag(std::string name, bool def, std::string description) {
  OptionSchema o;
  o.name = std::move(name);
  o.type = OptionType::kBool;
  o.default_value = def;
  o.description = std::move(description);
  return o;
}

inline OptionSchema Choice(std::string name, std::string def, std::vector<std::string> choices,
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
inline std::vector<OptionSchema> ScheduleOptions() {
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

// A float as a person writes it (1e-05, 0.0003), for messages.
inline std::string ShortNumber(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// The schedule's rules between options (ScheduleOptions beside `steps` and
// `learning_rate`), for StageSchema::check: with lr_schedule cosine, warmup_steps below
// steps and min_learning_rate at most learning_rate. "" when they hold.
inline std::string ScheduleProblem(const StageOptions& o) {
  if (o.GetString("lr_schedule") != "cosine") return "";
  if (o.GetInt("warmup_steps") >= o.GetInt("steps"))
    return "warmup_steps " + std::to_string(o.GetInt("warmup_steps")) + " is not below steps " +
           std::to_string(o.GetInt("steps")) +
           " (rule: a cosine schedule anneals after its "
           "warm-up)";
  if (o.GetFloat("min_learning_rate") > o.GetFloat("learning_rate"))
    return "min_learning_rate " + ShortNumber(o.GetFloat("min_learning_rate")) +
           " is above learning_rate " + ShortNumber(o.GetFloat("learning_rate")) +
           " (rule: min_learning_rate <= learning_rate)";
  return "";
}

// When a training stage gives up on a diverged model (TrainingLoopOptions::max_skipped_steps).
inline OptionSchema MaxSkippedStepsOption() {
  return Int("max_skipped_steps", 10, 0, 100000000, "steps",
             "The stage fails as diverged when more consecutive steps than this are skipped "
             "for a non-finite gradient, or when no step updated the model; 0: at the "
             "first skipped step.");
}

// The metric history's sampling (stages/metrics_log.h).
inline OptionSchema MetricsEveryOption() {
  return Int("metrics_every", 1, 0, 1000000, "steps",
             "Rank 0 appends a row of losses, EMA, learning rate, gradient norm and timings "
             "to metrics.jsonl every this many steps, and at the last step; 0: no "
             "metrics.jsonl (the coordinator's history from progress reports stays).");
}

// A timeline of the first steps per rank (stages/step_trace.h).
inline std::vector<OptionSchema> TraceOptions() {
  return {Flag("trace", false,
               "Write a Chrome trace per rank (rank-<r>/trace.json; open it in Perfetto or "
               "chrome://tracing): forward, loss sync, backward, each gradient bucket's "
               "exchange and the optimiser of the first trace_steps steps of the attempt."),
          Int("trace_steps", 100, 1, 100000, "steps", "Steps the trace covers.")};
}

// The schema tables, one function per family of stages (stage_schemas_models.cc,
// stage_schemas_tools.cc); MakeSchemas (stage_schemas.cc) calls them in a fixed order.
void AddWlamSchemas(std::vector<StageSchema>* all);
void AddGpmSchemas(std::vector<StageSchema>* all);
void AddRecordSchema(std::vector<StageSchema>* all);
void AddEvalSchema(std::vector<StageSchema>* all);
void AddRegressSchema(std::vector<StageSchema>* all);

}  // namespace wla3::jobs::schema
