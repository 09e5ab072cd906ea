// Job specs: the YAML a user submits, parsed and validated into a JobSpec.
//
// Every key is documented in docs/job-spec.md. Parsing refuses unknown keys, wrong
// types, out-of-range values and unknown stages with "file:line:column: key: what is
// wrong (rule: ...)", so a bad spec is refused at submission before anything runs.
//
//   Expected<JobSpec> spec = ParseJobSpec(yaml_text, "deploy/jobs/doctor.yaml");
//   if (!spec.ok()) { std::cerr << spec.status().message(); return 4; }
//   for (const StageSpec& st : spec->pipeline) ...
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/jobs/path_rules.h"
#include "wla3/jobs/stage_schema.h"

namespace wla3::jobs {

// The job-spec format version this build reads.
inline constexpr int kJobSpecVersion = 1;

struct WorldSize {
  int min = 1;  // REQUIRES: 1 <= min <= max
  int max = 1;  // REQUIRES: max <= kMaxWorldSize
};
inline constexpr int kMaxWorldSize = 1024;
inline constexpr int kMaxPipelineStages = 32;
inline constexpr int kMaxAttempts = 20;

struct StageSpec {
  std::string name;  // unique within the job; Default: the stage kind
  std::string kind;  // a kind known to the schema registry
  WorldSize world;   // Default: the schema's default world size
  int max_attempts = 3;
  // Steps between checkpoints; 0: the stage's own choice. Unit: steps.
  int64_t checkpoint_interval = 0;
  StageOptions options;  // validated, every option present
};

struct JobSpec {
  int version = kJobSpecVersion;
  std::string name;                             // REQUIRED: [a-z0-9_.-]{1,64}
  std::string preset = "tiny";                  // tiny | small | paper
  uint64_t seed = 0;                            // base seed of every random draw
  int max_attempts = 3;                         // default of each stage's max_attempts
  int64_t checkpoint_interval = 0;              // default of each stage's interval
  std::map<std::string, std::string> datasets;  // name -> path or URI
  std::vector<StageSpec> pipeline;              // REQUIRED: 1..kMaxPipelineStages
};

// Parses and validates `yaml`. `source_name` (a file name) prefixes every error.
// Errors: InvalidArgument (syntax, unknown key, wrong type, missing key, a path option
// outside the roots), OutOfRange (a value outside its rule), NotFound (unknown stage
// kind). Path options (OptionSchema::path) are checked with CheckPathOption against
// `roots`; without roots (offline validation) only relative ones, which must stay
// inside the job's artifacts.
Expected<JobSpec> ParseJobSpec(std::string_view yaml, std::string_view source_name,
                               const PathRoots* roots = nullptr);
// Reads the file, then ParseJobSpec. Errors as above plus IoError.
Expected<JobSpec> LoadJobSpecFile(const std::string& path);
// Upper bound on a spec's size in bytes; larger texts are refused before parsing.
inline constexpr size_t kMaxJobSpecBytes = 1 << 20;

}  // namespace wla3::jobs
