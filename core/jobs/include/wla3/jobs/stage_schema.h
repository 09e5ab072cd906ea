// The stage-option schema registry: for every stage kind a job may name, every option
// with its type, default (per preset), unit and validation rule. Pure data, so that the
// coordinator can validate a job spec without linking any stage implementation.
//
//   const StageSchema* s = FindStageSchema("doctor");
//   for (const OptionSchema& o : s->options) std::cout << o.name << " " << o.Rule();
//
// Adding a stage: add its schema to MakeSchemas() in src/stage_schemas.cc and its
// implementation to the stage registry in core/stages; docs/job-spec.md lists both.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::jobs {

enum class OptionType { kInt, kFloat, kBool, kString, kEnum };
std::string_view OptionTypeName(OptionType type);  // "int", "float", ...

// A validated option value. kInt -> int64_t, kFloat -> double, kBool -> bool,
// kString and kEnum -> std::string.
using OptionValue = std::variant<int64_t, double, bool, std::string>;
std::string OptionValueToString(const OptionValue& v);

struct OptionSchema {
  std::string name;
  OptionType type = OptionType::kInt;
  OptionValue default_value = int64_t{0};
  // Overrides of the default for a preset ("tiny", "small", "paper").
  std::map<std::string, OptionValue> preset_defaults;
  std::string unit;  // "" when dimensionless
  // Inclusive bounds for kInt and kFloat.
  std::optional<double> min;
  std::optional<double> max;
  // Allowed values for kEnum.
  std::vector<std::string> choices;
  // kString: when set, a value must match this ECMAScript regex; `form` says it for a
  // person ("left,top,right,bottom fractions"). Checks the stage makes on the numbers
  // themselves come later, with the option named.
  std::string pattern;
  std::string form;
  std::string description;
  // kString: a path, or comma-separated paths, that must stay inside the job's
  // artifacts or a data root (jobs/path_rules.h), at submit and again at the worker.
  bool path = false;

  // The rule as a person reads it: "16 <= gemm_n <= 4096", "one of: a, b", "any".
  std::string Rule() const;
  const OptionValue& DefaultFor(std::string_view preset) const;
  // OK, or OutOfRange/InvalidArgument with the rule that `v` breaks (no location).
  Status Check(const OptionValue& v) const;
};

class StageOptions;

struct StageSchema {
  std::string kind;  // the name a job spec uses: `stage: doctor`
  std::string description;
  std::string step_unit;  // what one progress step is ("round", "step")
  // Each rank does its own share of the units (episodes shared round-robin) and reports
  // its own step / total: the stage's progress is the sum over ranks. Otherwise every
  // rank runs the same steps (data-parallel training) and rank 0's progress is the
  // stage's.
  bool ranks_share_work = false;
  int default_world_min = 1;
  int default_world_max = 1;
  // The stage writes its own metrics.jsonl (a training stage: a row per step; eval: a
  // row per episode). Otherwise the worker writes rank 0's progress reports there.
  bool writes_metrics_history = false;
  std::vector<OptionSchema> options;
  // A rule between options (one option's bound is another's value), checked when a spec
  // is parsed, after each option's own bounds: the problem in words, or "" when the
  // options agree. Empty: no such rule.
  std::function<std::string(const StageOptions&)> check;

  const OptionSchema* Find(std::string_view option) const;
  // InvalidArgument with `check`'s problem, naming the stage kind; Ok without a rule.
  // Every builder of StageOptions calls it: the spec parser (with the file and line),
  // StageOptions::FromJson and the stage runner of tests/bench.
  Status CheckRules(const StageOptions& options) const;
};

// Every stage kind a job may use, in documentation order.
const std::vector<StageSchema>& AllStageSchemas();
// nullptr when `kind` is not a known stage.
const StageSchema* FindStageSchema(std::string_view kind);

// The presets a job may name. tiny: tests and the quickstart; small: a CPU hour;
// paper: the paper's widths.
const std::vector<std::string>& KnownPresets();

// Every option of a stage, validated and complete (defaults filled in). Typed getters
// return the stored value; asking for an option the schema lacks, or with the wrong
// type, is a broken invariant (the schema and the stage disagree).
class StageOptions {
 public:
  StageOptions() = default;
  void Set(std::string name, OptionValue v) { values_[std::move(name)] = std::move(v); }
  bool Has(std::string_view name) const { return values_.count(std::string(name)) > 0; }
  int64_t GetInt(std::string_view name) const;
  double GetFloat(std::string_view name) const;  // accepts an int value too
  bool GetBool(std::string_view name) const;
  const std::string& GetString(std::string_view name) const;
  const std::map<std::string, OptionValue>& values() const { return values_; }

  // A flat JSON object; FromJson checks the values against `schema` again. An option
  // `schema` has and the JSON lacks takes its default (OptionSchema::default_value, not a
  // preset's): a job accepted before a newer worker's schema gained the option runs as
  // it would have. A key `schema` does not know is refused (InvalidArgument).
  std::string ToJson() const;
  static Expected<StageOptions> FromJson(std::string_view json, const StageSchema& schema);

  bool operator==(const StageOptions& o) const { return values_ == o.values_; }

 private:
  std::map<std::string, OptionValue> values_;
};

}  // namespace wla3::jobs
