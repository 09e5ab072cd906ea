// The table of every stage's schema, in the order `wla3 stages` and docs/job-spec.md
// list them: the doctor's here, the others from the stage_schemas_*.cc files (one per
// family of stages), all built with schema_builders.h. The types and the checks the
// tables use are stage_schema.cc's.
#include "schema_builders.h"
#include "wla3/jobs/stage_schema.h"

namespace wla3::jobs {
namespace {

using namespace schema;  // the builders and the tables' Add* functions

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

const std::vector<StageSchema>& AllStageSchemas() {
  static const std::vector<StageSchema> kSchemas = MakeSchemas();
  return kSchemas;
}

const StageSchema* FindStageSchema(std::string_view kind) {
  for (const auto& s : AllStageSchemas())
    if (s.kind == kind) return &s;
  return nullptr;
}

}  // namespace wla3::jobs
