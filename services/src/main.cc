// wla3-policy: the policy service. Loads a GPM checkpoint (or, with --policy zero, the
// zero-compute transport yardstick), subscribes to observations and publishes action
// chunks, per-chunk timing and its metadata/health on the robot-facing topics
// (docs/policy.md, docs/topics.md "Policy topics").
//
//   wla3-policy --checkpoint artifacts/gpm_post/policy.ckpt --flow-steps 10 --rtc on
//   wla3-policy --policy zero            # no model: measures the DDS loop alone
//   wla3-policy --checkpoint X --metrics :9464   # and Prometheus /metrics on 127.0.0.1:9464
#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <iostream>

#include "wla3/common/build_info.h"
#include "wla3/common/command_line.h"
#include "wla3/common/log.h"
#include "wla3/dds/participant_flags.h"
#include "wla3/policy/server.h"
#include "wla3/policy/zero_policy.h"
#ifdef WLA3_POLICY_HAVE_GPM
#include "wla3/policy/gpm_policy.h"
#endif

using namespace wla3;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

int Fail(const Status& s, int code) {
  std::cerr << "wla3-policy: " << s.ToString() << "\n";
  return code;
}

}  // namespace

// Long by design: wla3-policy's flags with their help and checks, in one place as CLI11
// builds them; the service itself is PolicyEngine and PolicyServer.
int main(int argc, char** argv) {
  CLI::App app{"wla3-policy: serve a trained GPM to robots over DDS"};
  app.set_version_flag("--version", VersionString("wla3-policy"));
  std::string log_level = "warning", policy_kind = "gpm", rtc = "off", embodiment = "agibot_g1";
  std::string checkpoint;
  int flow_steps = 10, threads = 1;
  dds::ParticipantFlags dds_flags;
  float rtc_max_guidance = 5.0f, noise_scale = 1.0f;
  policy::ServerOptions so;
  app.add_option("--checkpoint", checkpoint, "gpm_post or gpm_mid checkpoint to serve");
  app.add_option("--policy", policy_kind,
                 "gpm (needs --checkpoint) or zero (zero-compute transport yardstick, no model)")
      ->capture_default_str();
  dds_flags.Add(app);
  app.add_option("--log-level", log_level, "debug, info, warning, error, off")
      ->capture_default_str();
  app.add_option("--flow-steps", flow_steps, "Euler steps per chunk (1..1000)")
      ->capture_default_str();
  app.add_option("--seed", so.engine.seed, "seed of the chunk noise (with robot, episode, obs seq)")
      ->capture_default_str();
  app.add_option("--rtc", rtc, "real-time chunking: on or off")->capture_default_str();
  app.add_option("--rtc-max-guidance", rtc_max_guidance,
                 "largest RTC guidance gain (beta), (0, 100]")
      ->capture_default_str();
  app.add_option("--noise-scale", noise_scale,
                 "scale of the flow's initial noise, [0, 2]: 1 as trained, 0 deterministic")
      ->capture_default_str();
  app.add_option("--threads", threads, "intra-op compute threads for inference (1..256)")
      ->capture_default_str();
  app.add_option("--embodiment", embodiment, "embodiment served")->capture_default_str();
  app.add_option("--max-robots", so.engine.max_robots, "robots served at once")
      ->capture_default_str();
  app.add_option("--idle-forget-s", so.engine.idle_forget_s,
                 "a robot silent this long gives its slot to a new one, s")
      ->capture_default_str();
  app.add_option("--max-jump", so.engine.max_jump,
                 "largest |first action - current state| of a joint, rad")
      ->capture_default_str();
  app.add_option("--max-step-jump", so.engine.max_step_jump,
                 "largest change of a joint between consecutive rows, rad")
      ->capture_default_str();
  app.add_option("--clamp-margin", so.engine.clamp_margin,
                 "actions beyond a limit by at most this fraction of its range are clamped")
      ->capture_default_str();
  app.add_option("--service-id", so.service_id, "name on the status topic");
  app.add_option("--namespaces", so.namespaces,
                 "ROS 2 namespaces whose robot topics to serve, comma-separated ('/': the "
                 "shared rt/wla3/... topics; 'lab/g1a': rt/lab/g1a/wla3/...). Default: /")
      ->delimiter(',');
  app.add_option("--status-period-ms", so.status_period_ms, "status publishing period")
      ->capture_default_str();
  app.add_option("--metrics", so.metrics_listen,
                 "serve Prometheus /metrics on HOST:PORT (':PORT' binds 127.0.0.1; port 0 picks "
                 "a free one, named on the ready line)");
  app.add_option("--max-chunks", so.max_chunks, "exit after publishing this many chunks (0: never)")
      ->capture_default_str();
  app.footer(Examples(
      {"wla3-policy --checkpoint gpm_post.ckpt",
       "wla3-policy --checkpoint gpm_post.ckpt --flow-steps 10 --rtc on --metrics :9464",
       "wla3-policy --policy zero   # no model: the DDS loop alone",
       "wla3-policy --checkpoint gpm_post.ckpt --namespaces /,g1a,g1b   # three topic sets"}));
  if (auto rc = ParseCommandLine(app, argc, argv)) return *rc;

  auto level = ParseLogLevel(log_level);
  if (!level.ok()) return Fail(level.status(), 2);
  SetLogLevel(*level);
  if (rtc != "on" && rtc != "off")
    return Fail(Status::InvalidArgument("--rtc must be on or off, not '" + rtc + "'"), 2);
  so.engine.rtc = rtc == "on";
  if (Status st = so.Validate(); !st.ok()) return Fail(st, 2);

  std::unique_ptr<policy::Policy> policy;
  if (policy_kind == "zero") {
    if (!checkpoint.empty())
      return Fail(Status::InvalidArgument("--policy zero takes no --checkpoint"), 2);
    policy::ZeroComputeOptions zo;
    zo.embodiment = embodiment;
    auto p = policy::MakeZeroComputePolicy(zo);
    if (!p.ok()) return Fail(p.status(), 2);
    policy = std::move(*p);
  } else if (policy_kind == "gpm") {
    if (checkpoint.empty())
      return Fail(Status::InvalidArgument(
                      "--checkpoint PATH is required (or --policy zero for the zero-compute "
                      "transport yardstick)"),
                  2);
#ifdef WLA3_POLICY_HAVE_GPM
    policy::GpmPolicyOptions go;
    go.checkpoint = checkpoint;
    go.embodiment = embodiment;
    go.flow_steps = flow_steps;
    go.threads = threads;
    go.rtc_max_guidance = rtc_max_guidance;
    go.noise_scale = noise_scale;
    // Bad option values are bad flags (exit 2), not an unusable checkpoint (exit 3).
    if (Status st = go.Validate(); !st.ok()) return Fail(st, 2);
    auto p = policy::LoadGpmPolicy(go);
    if (!p.ok()) return Fail(p.status(), 3);
    policy = std::move(*p);
#else
    return Fail(Status::FailedPrecondition("this build has no GPM inference (wla3_models)"), 3);
#endif
  } else {
    return Fail(Status::InvalidArgument("--policy must be gpm or zero, not '" + policy_kind + "'"),
                2);
  }

  auto opts = dds_flags.Resolve("wla3-policy");
  if (!opts.ok()) return Fail(opts.status(), 2);
  auto participant = dds::Participant::Create(*opts);
  if (!participant.ok()) return Fail(participant.status(), 4);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  auto c = policy::RunPolicyServer(**participant, *policy, so, g_stop);
  if (!c.ok()) return Fail(c.status(), 4);
  const auto& s = c->snapshot;
  std::cout << "wla3-policy stopped: observations " << s.observations << " chunks "
            << s.chunks_published << " rejected " << s.chunks_rejected << " bad_observations "
            << s.bad_observations << " robots " << s.robots.size() << " robots_refused "
            << s.robots_refused << std::endl;
  return 0;
}
