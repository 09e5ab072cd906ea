// The `wla3` command-line client's commands, over any ClientTransport (DDS in the
// binary, the in-process bus in tests). Each command writes to `out`/`err` and returns
// the process exit code (docs/cli.md):
//
//   0  success (watch: the job succeeded)
//   1  watch: the job failed
//   2  watch: the job was cancelled
//   3  no coordinator reachable, or it stopped answering (Unavailable, Timeout)
//   4  refused: bad spec, unknown job, wrong state (InvalidArgument, NotFound, ...)
//   5  internal error
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "wla3/cli/output.h"  // exit codes, numbers, tables
#include "wla3/common/status.h"
#include "wla3/jobs/transport.h"

namespace wla3::cli {

struct CliOptions {
  bool json = false;                  // machine-readable output (--json)
  int64_t request_timeout_ms = 4000;  // bound on each request, discovery included
  // watch: give up when the coordinator has not answered for this long. Unit: ms.
  int64_t watch_stale_ms = 30000;
  // watch: give up after this long in any case; 0: until the job ends. Unit: ms.
  int64_t watch_timeout_ms = 0;
  // watch: draw the bar in place (\r) instead of one line per change. Default: tty.
  bool interactive = false;
  // watch, interactive: the terminal's width; a longer line is cut to fit, so that
  // redrawing in place never wraps and leaves stale rows. 0: no limit.
  int columns = 0;
};

class Cli {
 public:
  // `transport`, `out` and `err` must outlive the Cli.
  Cli(jobs::ClientTransport* transport, CliOptions options, std::ostream& out, std::ostream& err);

  int Workers();
  // Applies `overrides` (--set, jobs/spec_overrides.h) and validates the result locally
  // (file:line:column errors without a round trip), then submits it; prints the job id
  // (or {"job_id": ...} with --json). `wait`: then follows it as Watch does, and the exit
  // code is how the job ended.
  int Submit(const std::string& path, const std::vector<std::string>& overrides = {},
             bool wait = false);
  // One job in detail, or (empty id) the list of recent jobs.
  // One job in detail, or (job_id empty) the newest `limit` jobs (0: the coordinator's
  // default, 50), only those queued or running when `active_only`.
  int Status(const std::string& job_id, bool active_only = false, int limit = 0);
  // Follows the job until it ends: a progress bar for the running stage (step/total,
  // rate, ETA, latest metrics), then the result. Exit code: how the job ended.
  int Watch(const std::string& job_id);
  int Cancel(const std::string& job_id);
  // The job's events (submissions, attempts, every stage log line the workers stream).
  // `follow`: then the new ones as they come, polling every `follow_period_ms`, until
  // the job has ended and its last events are shown; the exit code is then the job's
  // (as watch). Gives up when the coordinator has not answered for watch_stale_ms.
  int Logs(const std::string& job_id, bool follow = false, int64_t follow_period_ms = 1000);
  // A job's metric history per stage: one table per stage (its step unit, seconds since its
  // first row, then each metric to 4 significant digits), or CSV (stage,step,time_ms, then
  // every metric name, full precision), or the reply's JSON. `stage`: empty for all, an
  // index, or a stage name (refused, exit 4, naming the job's stages, when none has it).
  // `limit`: most rows per stage, thinned evenly (the first and last kept).
  int Metrics(const std::string& job_id, const std::string& stage, bool csv, int limit);
  // The same history drawn: per stage with at least two rows, `out_dir`/<index>-<name>.png
  // (panels from PlanPlotPanels, raw and smoothed curves, log axes where values span more
  // than a factor 20), beside its data (.dat) and gnuplot script (.gp). Needs gnuplot on
  // PATH (exit 5 saying so otherwise); each drawing is bounded to 60 s. Prints one line
  // per stage; exit 4 when no stage could be drawn.
  int Plot(const std::string& job_id, const std::string& stage, const std::string& out_dir,
           int limit);
  // A job's artifact files over the control plane, from any host: without `get`, the
  // files under `under` (a path relative to the job's folder, e.g. "6-eval/videos"; empty:
  // all) with their sizes; with `get`, each of them downloaded to <out_dir>/<its path>
  // in bounded chunks (a file that changes size meanwhile is refused, exit 4). Exit 4
  // when nothing matches `under` or the path is refused (outside the job's folder).
  int Artifacts(const std::string& job_id, const std::string& under, bool get,
                const std::string& out_dir);

 private:
  // The kOpMetrics reply (JSON text) with its "stages" filtered to `stage` (as Metrics
  // documents); on failure prints the error and returns its exit code in `code`.
  bool FetchMetrics(const std::string& job_id, const std::string& stage, int limit,
                    std::string* body, int* code);
  // Sends a request; on failure prints the error and returns its exit code in `code`.
  bool Request(jobs::ControlRequestMsg req, jobs::ControlReplyMsg* reply, int* code);

  jobs::ClientTransport* transport_;
  CliOptions options_;
  std::ostream& out_;
  std::ostream& err_;
  std::string client_id_;
  int submits_ = 0;
};

// `wla3 validate FILE`: the checks `submit` makes before it sends anything (YAML syntax,
// keys, types, every option's rule, stage kinds), with the same file:line:column errors
// and exit code, and no coordinator needed. On success prints the job's name, preset,
// seed and stages (kind, world size), or {"valid": true, ...} with `json`.
// `overrides` as Submit's.
int Validate(const std::string& path, const std::vector<std::string>& overrides, bool json,
             std::ostream& out, std::ostream& err);

// One panel of `wla3 plot`: the metrics drawn on one pair of axes.
struct PlotPanel {
  std::string title;
  std::string ylabel;
  bool log_candidate = false;  // drawn on a log axis when its values span a factor 20
  std::vector<std::string> metrics;
};
// Groups metric names into panels: the losses, the EMA normalisers, the learning rate,
// the gradient norm, the *_ms timings, the *_per_s rates, world size and generation, then
// one panel for each other metric; "skipped" and "time_ms" are not drawn.
std::vector<PlotPanel> PlanPlotPanels(const std::vector<std::string>& metrics);

}  // namespace wla3::cli
