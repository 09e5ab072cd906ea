// wla3: the command-line client. See docs/cli.md.
//
//   wla3 submit deploy/jobs/doctor.yaml      -> job-1  (--set KEY=VALUE, --wait)
//   wla3 watch job-1                         progress, then the result; exit code = outcome
//   wla3 status [job-1] | workers | logs job-1 | cancel job-1     (--json on each)
//   wla3 metrics job-1 [--stage gpm_mid] [--csv]   metric history per stage
//   wla3 plot job-1 --out curves/            the same history as labelled PNG curves
//   wla3 artifacts job-1 [PATH] [--get]      a job's files, listed or downloaded over DDS
//   wla3 validate deploy/jobs/quickstart.yaml   the submit checks, offline
//   wla3 security check DIR                  what is wrong with a DDS Security bundle
//   wla3 topic list | echo TOPIC | hz TOPIC  the robot and policy topics, as ros2 topic
#include <sys/ioctl.h>
#include <unistd.h>

#include <iostream>

#include <CLI/CLI.hpp>

#include "wla3/cli/cli.h"
#include "wla3/cli/security_command.h"
#include "wla3/cli/topic_command.h"
#include "wla3/jobs/process_flags.h"

// Long by design: the CLI's whole surface, every subcommand with its flags and help, in
// one place as CLI11 builds it; each command's work is a Cli method (cli.h).
int main(int argc, char** argv) {
  using namespace wla3;
  CLI::App app{"wla3: submit, watch and inspect wla3 jobs"};
  app.require_subcommand(1);
  jobs::ProcessFlags flags;
  flags.Add(app, "wla3");
  cli::CliOptions opts;
  opts.interactive = ::isatty(STDOUT_FILENO) != 0;
  if (winsize w{}; opts.interactive && ::ioctl(STDOUT_FILENO, TIOCGWINSZ, &w) == 0)
    opts.columns = w.ws_col;
  app.add_flag("--json", opts.json, "machine-readable output");
  app.add_option("--timeout-ms", opts.request_timeout_ms,
                 "bound on each request to the coordinator, discovery included")
      ->capture_default_str();
  std::string job, file;
  auto* workers = app.add_subcommand("workers", "list the workers the coordinator knows");
  auto* submit = app.add_subcommand("submit", "submit a job spec (YAML); prints the job id");
  submit->add_option("file", file, "job spec file")->required();
  std::vector<std::string> overrides;
  bool submit_wait = false;
  auto set_help = "override a key before submitting: KEY=VALUE or STAGE.KEY=VALUE (repeatable)";
  submit->add_option("--set", overrides, set_help)->allow_extra_args(false);
  submit->add_flag("--wait", submit_wait, "then follow the job; exit code: how it ended");
  submit->footer(
      "examples:\n  wla3 submit deploy/jobs/quickstart.yaml --wait\n"
      "  wla3 submit deploy/jobs/quickstart.yaml --set gpm_mid.steps=600 --set seed=3");
  auto* status = app.add_subcommand("status", "a job in detail, or the recent jobs");
  status->add_option("job", job, "job id");
  bool status_active = false;
  int status_limit = 0;
  status->add_flag("--active", status_active, "only jobs queued or running");
  status->add_option("--limit", status_limit, "the newest N jobs (default 50)")
      ->check(CLI::Range(1, 10000));
  status->footer("examples:\n  wla3 status\n  wla3 status --active --limit 5\n  wla3 status job-1");
  auto* watch = app.add_subcommand("watch", "follow a job until it ends");
  watch->add_option("job", job, "job id")->required();
  int64_t watch_timeout_s = 0;
  watch->add_option("--timeout-s", watch_timeout_s, "give up after this long (0: never)");
  watch->add_flag("--no-tty{false}", opts.interactive, "one line per update, never redraw");
  auto* cancel = app.add_subcommand("cancel", "cancel a job");
  cancel->add_option("job", job, "job id")->required();
  auto* logs = app.add_subcommand("logs", "a job's events");
  logs->add_option("job", job, "job id")->required();
  bool logs_follow = false;
  logs->add_flag("-f,--follow", logs_follow,
                 "then the new events as they come, until the job ends (exit code: its outcome)");
  logs->footer("examples:\n  wla3 logs job-1\n  wla3 logs -f job-1");
  auto* metrics = app.add_subcommand("metrics", "a job's metric history per stage");
  metrics->add_option("job", job, "job id")->required();
  std::string metrics_stage;
  bool metrics_csv = false;
  int metrics_limit = 1000;
  metrics->add_option("--stage", metrics_stage, "only this stage: its name or index");
  metrics->add_flag("--csv", metrics_csv, "CSV: stage,step,time_ms, then every metric");
  metrics->add_option("--limit", metrics_limit, "most rows per stage, thinned evenly")
      ->check(CLI::Range(2, 100000))
      ->capture_default_str();
  auto* plot = app.add_subcommand("plot", "a job's metric history as PNG curves (gnuplot)");
  plot->add_option("job", job, "job id")->required();
  std::string plot_stage, plot_out;
  int plot_limit = 2000;
  plot->add_option("--stage", plot_stage, "only this stage: its name or index");
  plot->add_option("--out", plot_out, "folder for <index>-<stage>.png, .dat and .gp")->required();
  plot->add_option("--limit", plot_limit, "most rows per stage, thinned evenly")
      ->check(CLI::Range(2, 100000))
      ->capture_default_str();
  plot->footer("example: wla3 plot job-3 --stage gpm_mid --out curves/");
  auto* artifacts = app.add_subcommand(
      "artifacts", "list a job's artifact files, or download them (--get), over DDS");
  artifacts->add_option("job", job, "job id")->required();
  std::string artifacts_path, artifacts_out = ".";
  bool artifacts_get = false;
  artifacts->add_option("path", artifacts_path,
                        "a file or folder relative to the job's folder (default: all)");
  artifacts->add_flag("--get", artifacts_get, "download the files to --out, keeping their paths");
  artifacts->add_option("--out", artifacts_out, "folder to download into")->capture_default_str();
  artifacts->footer(
      "examples:\n  wla3 artifacts job-1\n  wla3 artifacts job-1 7-eval/videos\n"
      "  wla3 artifacts job-1 6-gpm_post/gpm_post.ckpt --get --out ./policy");
  auto* validate = app.add_subcommand(
      "validate", "check a job spec as submit does, without a coordinator; prints its stages");
  validate->add_option("file", file, "job spec file")->required();
  validate->add_option("--set", overrides, set_help)->allow_extra_args(false);
  auto* security = app.add_subcommand(
      "security", "DDS Security bundles (deploy/security/make-pki, docs/security.md)");
  security->require_subcommand(1);
  std::string bundle;
  int doc_days = 365;
  auto* sec_check = security->add_subcommand(
      "check", "what is wrong with a bundle: each file and the reason; exit 0 if nothing");
  sec_check->add_option("dir", bundle, "bundle folder")->required();
  sec_check->add_flag("--json", opts.json, "machine-readable output");
  auto* sec_docs = security->add_subcommand(
      "documents", "write the governance and each identity's permissions (unsigned XML)");
  sec_docs->add_option("dir", bundle, "bundle folder with identities/NAME/cert.pem")->required();
  sec_docs->add_option("--days", doc_days, "validity of the permissions")
      ->check(CLI::Range(1, 36500))
      ->capture_default_str();
  bool encrypt_collective = false;
  sec_docs->add_flag("--encrypt-collective", encrypt_collective,
                     "encrypt the collective's gradients too (default: signed only)");
  auto* topic = app.add_subcommand(
      "topic", "the robot and policy topics on the domain, as `ros2 topic` (docs/topics.md)");
  topic->require_subcommand(1);
  cli::TopicOptions topic_opts;
  std::string topic_name;
  auto* topic_list = topic->add_subcommand(
      "list", "each topic's type and the writers and readers discovered on it");
  topic_list->add_option("--window-s", topic_opts.window_s, "how long to discover")
      ->capture_default_str();
  auto* topic_echo = topic->add_subcommand("echo", "a topic's samples as JSON lines");
  topic_echo->add_option("topic", topic_name, "rt/wla3/... or /wla3/...")->required();
  topic_echo->add_option("--count", topic_opts.count, "stop after N samples (0: until timeout)")
      ->capture_default_str();
  topic_echo->add_option("--timeout-s", topic_opts.timeout_s, "stop after this long")
      ->capture_default_str();
  auto* topic_hz = topic->add_subcommand("hz", "how often a topic's samples arrive");
  topic_hz->add_option("topic", topic_name, "rt/wla3/... or /wla3/...")->required();
  topic_hz->add_option("--window-s", topic_opts.window_s, "how long to measure")
      ->capture_default_str();
  topic->footer(
      "examples:\n  wla3 topic list\n  wla3 topic echo rt/wla3/policy_status --count 1\n"
      "  wla3 topic hz /wla3/observations --window-s 5");
  for (auto* sub : {topic_list, topic_hz})
    sub->add_flag("--json", topic_opts.json, "one JSON object");
  for (auto* sub :
       {workers, submit, status, watch, cancel, logs, metrics, plot, artifacts, validate}) {
    sub->add_flag("--json", opts.json, "machine-readable output");
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int rc = app.exit(e);
    return rc == 0 ? 0 : cli::kExitRefused;
  }
  opts.watch_timeout_ms = watch_timeout_s * 1000;
  // Offline: no DDS participant, no coordinator.
  if (*validate) return cli::Validate(file, overrides, opts.json, std::cout, std::cerr);
  if (*sec_check) return cli::SecurityCheck(bundle, opts.json, std::cout, std::cerr);
  if (*sec_docs)
    return cli::SecurityDocuments(bundle, doc_days, encrypt_collective, std::cout, std::cerr);
  auto dds_opts = flags.Resolve();
  if (!dds_opts.ok()) {
    std::cerr << "wla3: " << dds_opts.status().message() << "\n";
    return cli::kExitRefused;
  }
  if (*topic) {
    // A participant of its own, on the same flags: the robot topics need no coordinator.
    dds::ParticipantOptions po = dds_opts->participant;
    po.name = "wla3-topic";
    auto participant = dds::Participant::Create(po);
    if (!participant.ok()) {
      std::cerr << "wla3: " << participant.status().message() << "\n";
      return cli::ExitCodeFor(participant.status());
    }
    if (*topic_list) return cli::TopicList(**participant, topic_opts, std::cout, std::cerr);
    if (*topic_echo)
      return cli::TopicEcho(**participant, topic_name, topic_opts, std::cout, std::cerr);
    return cli::TopicHz(**participant, topic_name, topic_opts, std::cout, std::cerr);
  }
  // The CLI only talks; keep its DDS logging quiet unless asked.
  auto transport = jobs::MakeDdsClientTransport(*dds_opts);
  if (!transport.ok()) {
    std::cerr << "wla3: " << transport.status().message() << "\n";
    return cli::ExitCodeFor(transport.status());
  }
  cli::Cli c(transport->get(), opts, std::cout, std::cerr);
  if (*workers) return c.Workers();
  if (*submit) return c.Submit(file, overrides, submit_wait);
  if (*status) return c.Status(job, status_active, status_limit);
  if (*watch) return c.Watch(job);
  if (*cancel) return c.Cancel(job);
  if (*logs) return c.Logs(job, logs_follow);
  if (*metrics) return c.Metrics(job, metrics_stage, metrics_csv, metrics_limit);
  if (*plot) return c.Plot(job, plot_stage, plot_out, plot_limit);
  if (*artifacts) return c.Artifacts(job, artifacts_path, artifacts_get, artifacts_out);
  return cli::kExitRefused;
}
