// wla3_wlam_run: runs one rank of a `wlam`, `annotate` or `probe` stage in this process,
// with the schema's defaults for a preset and key=value overrides, printing progress
// and the stage's result row. Ranks of one attempt are separate processes started with
// the same --attempt and --world (they find each other over shared memory and DDS on
// --domain). Used by tests/bench/wlam/run.sh for the numbers in docs/results.md and
// docs/benchmarks.md; jobs through the coordinator run the same stages.
//
//   wla3_wlam_run --stage wlam --preset small --artifacts out/0-wlam --seed 1
//       --set data=/data/eps --set steps=100      (one command line)
#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "wla3/dds/participant.h"
#include "wla3/jobs/stage_schema.h"
#include "wla3/stages/stage_registry.h"

namespace {

using namespace wla3;

class PrintReporter final : public stages::Reporter {
 public:
  explicit PrintReporter(int64_t every) : every_(every) {}
  void Progress(int64_t step, int64_t total, const stages::Metrics& metrics) override {
    if (step % every_ != 0 && step != total) return;
    std::printf("progress %lld/%lld", static_cast<long long>(step), static_cast<long long>(total));
    for (const auto& [k, v] : metrics) std::printf(" %s=%.5g", k.c_str(), v);
    std::printf("\n");
    std::fflush(stdout);
  }
  void Log(const std::string& line) override { std::printf("log %s\n", line.c_str()); }
  void Checkpoint(int64_t step, const std::string& path) override {
    std::printf("checkpoint %lld %s\n", static_cast<long long>(step), path.c_str());
  }

 private:
  int64_t every_;
};

int Run(int argc, char** argv) {
  CLI::App app("run one rank of a WLAM stage in-process");
  std::string kind, preset = "tiny", artifacts, attempt = "wlam-run", resume;
  std::vector<std::string> sets;
  uint64_t seed = 1;
  int rank = 0, world = 1, domain = 77;
  int64_t every = 10, resume_step = 0;
  app.add_option("--stage", kind, "wlam, annotate or probe")->required();
  app.add_option("--preset", preset, "tiny, small or paper");
  app.add_option("--artifacts", artifacts, "the stage's artifact folder")->required();
  app.add_option("--seed", seed, "the job seed");
  app.add_option("--rank", rank, "this rank");
  app.add_option("--world", world, "ranks of the attempt");
  app.add_option("--attempt", attempt, "attempt id shared by the ranks");
  app.add_option("--domain", domain, "DDS domain of the collective presence");
  app.add_option("--set", sets, "option override key=value (repeatable)");
  app.add_option("--every", every, "print every N progress steps");
  app.add_option("--resume", resume, "checkpoint to resume from");
  app.add_option("--resume-step", resume_step, "its step");
  CLI11_PARSE(app, argc, argv);

  const jobs::StageSchema* schema = jobs::FindStageSchema(kind);
  if (schema == nullptr) {
    std::cerr << "unknown stage kind " << kind << "\n";
    return 2;
  }
  stages::StageContext ctx;
  for (const auto& o : schema->options) ctx.options.Set(o.name, o.DefaultFor(preset));
  for (const std::string& kv : sets) {
    const size_t eq = kv.find('=');
    const jobs::OptionSchema* o =
        eq == std::string::npos ? nullptr : schema->Find(kv.substr(0, eq));
    if (o == nullptr) {
      std::cerr << "--set " << kv << ": not an option of " << kind << "\n";
      return 2;
    }
    const std::string v = kv.substr(eq + 1);
    jobs::OptionValue value;
    switch (o->type) {
      case jobs::OptionType::kInt:
        value = int64_t{std::stoll(v)};
        break;
      case jobs::OptionType::kFloat:
        value = std::stod(v);
        break;
      case jobs::OptionType::kBool:
        value = v == "true" || v == "1";
        break;
      default:
        value = v;
    }
    wla3::Status s = o->Check(value);
    if (!s.ok()) {
      std::cerr << "--set " << kv << ": " << s.ToString() << "\n";
      return 2;
    }
    ctx.options.Set(o->name, value);
  }
  if (wla3::Status s = schema->CheckRules(ctx.options); !s.ok()) {
    std::cerr << s.ToString() << "\n";
    return 2;
  }
  ctx.attempt.job_id = "local";
  ctx.attempt.attempt_id = attempt;
  ctx.attempt.stage_kind = kind;
  ctx.attempt.stage_name = kind;
  ctx.attempt.rank = rank;
  ctx.attempt.world = world;
  ctx.attempt.seed = seed;
  ctx.attempt.artifact_dir = artifacts;
  ctx.attempt.resume_path = resume;
  ctx.attempt.resume_step = resume_step;
  dds::ParticipantOptions dds_options;
  dds_options.domain = domain;
  ctx.open_transport = collective::TransportFactoryFor(&dds_options);
  PrintReporter reporter(every);
  stages::CancellationToken cancel;
  ctx.reporter = &reporter;
  ctx.cancel = &cancel;
  auto stage = stages::StageRegistry::Builtin().Create(kind);
  if (!stage.ok()) {
    std::cerr << stage.status().ToString() << "\n";
    return 1;
  }
  const auto start = std::chrono::steady_clock::now();
  wla3::Expected<std::string> result = (*stage)->Run(ctx);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!result.ok()) {
    std::cerr << "stage " << kind << " failed: " << result.status().ToString() << "\n";
    return 1;
  }
  std::printf("result %s\nseconds %.1f\n", result->c_str(), seconds);
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return Run(argc, argv); }
