// wla3-g1sim: the G1 simulator's command line.
//   record       scripted-expert episodes to HDF5 (parallel worker processes)
//   render       a PNG contact sheet of every camera for one task and setting
//   inspect      validate episode files and print what they hold
//   run          the simulator as a DDS robot against a policy (success table)
//   expert-serve the scripted expert as a DDS policy (an oracle, for testing the loop)
//   replay       recorded g1 episodes through the robot loop's chunk path (in process)
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <filesystem>
#include <iomanip>
#include <iostream>

#include "wla3/common/build_info.h"
#include "wla3/common/command_line.h"
#include "wla3/common/log.h"
#include "wla3/data/episode.h"
#include "wla3/dds/participant_flags.h"
#include "wla3/g1sim/expert_server.h"
#include "wla3/g1sim/recorder.h"
#include "wla3/g1sim/replay.h"
#include "wla3/g1sim/robot_client.h"
#include "wla3/g1sim/video.h"

using namespace wla3;
using namespace wla3::g1sim;

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

int Fail(const Status& s) {
  std::cerr << "wla3-g1sim: " << s.ToString() << "\n";
  return 2;
}

struct RecordArgs {
  std::string task = "eraser", setting = "standard", family = "g1", out = "episodes";
  int episodes = 1, jobs = 1, size = 64, max_steps = 450, partial_steps = 0;
  double expert_noise = 1.0;
  uint64_t seed = 0;
  bool no_depth = false;
  bool mp4 = false;
};

int Record(const RecordArgs& a) {
  auto tasks = ParseTaskList(a.task);
  if (!tasks.ok()) return Fail(tasks.status());
  auto settings = ParseSettingList(a.setting);
  if (!settings.ok()) return Fail(settings.status());
  auto family = ParseFamily(a.family);
  if (!family.ok()) return Fail(family.status());
  if (a.episodes < 1 || a.jobs < 1 || a.jobs > 64)
    return Fail(Status::InvalidArgument("--episodes must be >= 1 and --jobs within 1..64"));
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec) return Fail(Status::IoError("cannot create " + a.out + ": " + ec.message()));
  std::vector<EpisodeOptions> all;
  for (Task t : *tasks)
    for (Setting s : *settings)
      for (int i = 0; i < a.episodes; ++i) {
        EpisodeOptions o;
        o.task = t, o.setting = s, o.family = *family, o.seed = a.seed + i;
        o.render.width = o.render.height = a.size;
        o.render.depth = !a.no_depth;
        o.max_steps = a.max_steps;
        o.partial_steps = a.partial_steps;
        o.expert_noise = a.expert_noise;
        if (auto st = o.Validate(); !st.ok()) return Fail(st);
        all.push_back(o);
      }
  // Worker k records episodes k, k+jobs, ...; each prints one line per episode.
  auto work = [&](int k) {
    int failures = 0;
    for (size_t i = k; i < all.size(); i += a.jobs) {
      data::Episode ep;
      auto r = RunExpertEpisode(all[i], &ep);
      const std::string path = a.out + "/" + EpisodeFileName(all[i]);
      if (!r.ok()) {
        std::cout << "episode " << path << " error " << r.status().ToString() << std::endl;
        ++failures;
        continue;
      }
      if (auto st = data::WriteEpisode(path, ep); !st.ok()) {
        std::cout << "episode " << path << " error " << st.ToString() << std::endl;
        ++failures;
        continue;
      }
      if (a.mp4) {
        auto videos = WriteCameraVideos(ep, path.substr(0, path.size() - 3));  // drop ".h5"
        if (!videos.ok()) {
          std::cout << "episode " << path << " error " << videos.status().ToString() << std::endl;
          ++failures;
          continue;
        }
      }
      std::cout << "episode " << path << " task " << TaskName(all[i].task) << " setting "
                << SettingName(all[i].setting) << " seed " << all[i].seed << " success "
                << (r->success ? 1 : 0) << " steps " << r->steps << (r->partial ? " partial 1" : "")
                << std::endl;
    }
    return failures;
  };
  if (a.jobs == 1) return work(0) == 0 ? 0 : 1;
  std::vector<pid_t> kids;
  for (int k = 0; k < a.jobs; ++k) {
    const pid_t pid = fork();
    if (pid < 0) return Fail(Status::Internal("fork failed"));
    if (pid == 0) _exit(work(k) == 0 ? 0 : 1);
    kids.push_back(pid);
  }
  int rc = 0;
  for (pid_t pid : kids) {
    int status = 0;
    waitpid(pid, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) rc = 1;
  }
  return rc;
}

int Render(const std::string& task_s, const std::string& setting_s, uint64_t seed, int size,
           const std::string& out) {
  auto task = ParseTask(task_s);
  if (!task.ok()) return Fail(task.status());
  auto setting = ParseSetting(setting_s);
  if (!setting.ok()) return Fail(setting.status());
  // Rows: g1 at the start, while carrying, at the end; then the human and UMI
  // families while carrying. Each row: the cameras then their depth.
  std::vector<std::vector<CameraFrame>> rows;
  for (Family fam : AllFamilies()) {
    EpisodeOptions o;
    o.task = *task, o.setting = *setting, o.family = fam, o.seed = seed;
    o.render.width = o.render.height = size;
    data::Episode ep;
    auto r = RunExpertEpisode(o, &ep);
    if (!r.ok()) return Fail(r.status());
    int carry = 0;
    for (int t = 0; t < ep.num_steps; ++t)
      if (ep.primitive.data[t] == static_cast<uint8_t>(Primitive::kTransport)) carry = t;
    std::vector<int> frames = {carry};
    if (fam == Family::kG1) frames = {0, carry, ep.num_steps - 1};
    const size_t px = static_cast<size_t>(size) * size;
    for (int t : frames) {
      std::vector<CameraFrame> row;
      for (const auto& [cam, img] : ep.images) {
        CameraFrame f;
        f.width = f.height = size;
        f.rgb.assign(img.data.begin() + t * px * 3, img.data.begin() + (t + 1) * px * 3);
        auto d = ep.depth.find(cam);
        if (d != ep.depth.end())
          f.depth_mm.assign(d->second.data.begin() + t * px, d->second.data.begin() + (t + 1) * px);
        row.push_back(std::move(f));
      }
      // Recorder order is alphabetical (std::map); show the head camera first.
      if (ep.images.count("head") && row.size() > 1)
        std::rotate(row.begin(), row.end() - 1, row.end());
      rows.push_back(std::move(row));
    }
  }
  if (auto st = WriteContactSheet(out, rows, std::max(1, 256 / size)); !st.ok()) return Fail(st);
  std::cout << "wrote " << out << "\n";
  return 0;
}

int Inspect(const std::vector<std::string>& files) {
  int bad = 0;
  for (const auto& f : files) {
    const data::ValidationReport rep = data::ValidateEpisodeFile(f);
    auto r = data::EpisodeReader::Open(f);
    if (r.ok()) {
      const auto& a = r->attributes();
      std::cout << f << ": family " << a.family << " embodiment " << a.embodiment << " task "
                << a.task << " setting " << a.setting << " seed " << a.seed << " arm " << a.arm
                << " steps " << r->num_steps() << " fps " << a.fps << " success "
                << (a.success ? 1 : 0) << (a.partial ? " partial 1" : "")
                << (a.takeover_step > 0 ? " takeover_step " + std::to_string(a.takeover_step) : "")
                << "\n  instruction: " << a.instruction << "\n";
    }
    for (const auto& line : rep.summary) std::cout << "  " << line << "\n";
    if (rep.ok()) {
      std::cout << f << ": OK\n";
    } else {
      ++bad;
      for (const auto& p : rep.problems) std::cout << f << ": INVALID: " << p << "\n";
    }
  }
  return bad == 0 ? 0 : 1;
}

Expected<std::unique_ptr<dds::Participant>> MakeParticipant(const dds::ParticipantFlags& f,
                                                            const std::string& name) {
  WLA3_ASSIGN_OR_RETURN(dds::ParticipantOptions opts, f.Resolve(name));
  return dds::Participant::Create(opts);
}

struct RunArgs {
  std::string task = "eraser", setting = "standard";
  RobotOptions robot;
  double min_rate = 0;
};

int Run(const dds::ParticipantFlags& d, RunArgs& a) {
  auto tasks = ParseTaskList(a.task);
  if (!tasks.ok()) return Fail(tasks.status());
  auto settings = ParseSettingList(a.setting);
  if (!settings.ok()) return Fail(settings.status());
  a.robot.tasks = *tasks;
  a.robot.settings = *settings;
  if (auto st = a.robot.Validate(); !st.ok()) return Fail(st);
  if (!a.robot.video_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(a.robot.video_dir, ec);
    if (ec) return Fail(Status::IoError("--video " + a.robot.video_dir + ": " + ec.message()));
  }
  if (!a.robot.takeover_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(a.robot.takeover_dir, ec);
    if (ec)
      return Fail(Status::IoError("--takeover " + a.robot.takeover_dir + ": " + ec.message()));
  }
  auto participant = MakeParticipant(d, "wla3-g1sim-run");
  if (!participant.ok()) return Fail(participant.status());
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  auto report = RunRobot(**participant, a.robot, &g_stop);
  if (!report.ok()) {
    Fail(report.status());
    // Options only the robot's participant can judge (a trust that needs the secure
    // profile) are usage errors like the rest.
    if (report.status().code() == Code::kInvalidArgument) return 2;
    return report.status().code() == Code::kCancelled ? 130 : 3;
  }
  std::cout << "\n"
            << report->SuccessTable() << "\nchunks " << report->counters.ToString() << std::endl;
  if (report->MinTaskRate() * 100 < a.min_rate) {
    std::cerr << "wla3-g1sim: a task is below --min-rate " << a.min_rate << "%\n";
    return 1;
  }
  return 0;
}

int Serve(const dds::ParticipantFlags& d, const ExpertServeOptions& o) {
  if (auto st = o.Validate(); !st.ok()) return Fail(st);
  auto participant = MakeParticipant(d, "wla3-g1sim-expert");
  if (!participant.ok()) return Fail(participant.status());
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  auto c = ServeExpert(**participant, o, g_stop);
  if (!c.ok()) return Fail(c.status());
  std::cout << "expert-serve stopped: observations " << c->observations << " answered "
            << c->answered << " plans " << c->plans << " bad_scene " << c->bad_scene << " results "
            << c->results << std::endl;
  return 0;
}

// Exit 0: every replay agrees with its recording; 1: one differs; 2: bad options or a
// file that cannot be replayed (reported, the other files are still replayed).
int Replay(const std::vector<std::string>& files, const ReplayOptions& o) {
  // Checked here, not by CLI11's required(): an empty list is a bad argument like any other.
  if (files.empty()) return Fail(Status::InvalidArgument("replay: no episode files given"));
  if (auto st = o.Validate(); !st.ok()) return Fail(st);
  int agree = 0, differ = 0, errors = 0;
  double max_dev = 0;
  for (const auto& f : files) {
    auto r = ReplayEpisodeFile(f, o);
    if (!r.ok()) {
      std::cerr << "wla3-g1sim: " << r.status().ToString() << std::endl;
      ++errors;
      continue;
    }
    std::cout << ReplayLine(*r) << std::endl;
    if (r->Agrees())
      ++agree;
    else
      ++differ;
    max_dev = std::max(max_dev, r->max_state_deviation);
  }
  std::cout << "replay summary: episodes " << files.size() << " agree " << agree << " differ "
            << differ << " errors " << errors << " max_state_dev " << std::scientific
            << std::setprecision(2) << max_dev << std::endl;
  if (errors > 0) return 2;
  return differ > 0 ? 1 : 0;
}

}  // namespace

// Long by design: every subcommand of wla3-g1sim with its flags and help, in one place as
// CLI11 builds it; the work of each is a library call (robot_client.h, recorder.h, ...).
int main(int argc, char** argv) {
  CLI::App app{"wla3-g1sim: the simulated AgiBot G1 tabletop (tasks, expert, recording)"};
  app.set_version_flag("--version", VersionString("wla3-g1sim"));
  app.require_subcommand(1);
  app.footer(
      Examples({"wla3-g1sim record --task all --family g1 --episodes 20 --out data/",
                "wla3-g1sim run --task eraser --episodes 10 --seed 1000 --lockstep --rate-hz 0",
                "wla3-g1sim expert-serve"}));
  std::string log_level = "warning";
  app.add_option("--log-level", log_level, "debug, info, warning, error, off");

  RecordArgs ra;
  auto* rec = app.add_subcommand("record", "record scripted-expert episodes to HDF5");
  rec->add_option("--task", ra.task, "task, comma list or 'all'")->capture_default_str();
  rec->add_option("--setting", ra.setting, "setting, comma list or 'all'")->capture_default_str();
  rec->add_option("--family", ra.family, "g1, human or umi")->capture_default_str();
  rec->add_option("--episodes", ra.episodes, "episodes per task and setting")
      ->capture_default_str();
  rec->add_option("--seed", ra.seed, "first seed")->capture_default_str();
  rec->add_option("--out", ra.out, "output folder")->capture_default_str();
  rec->add_option("--jobs", ra.jobs, "parallel worker processes")->capture_default_str();
  rec->add_option("--size", ra.size, "camera width and height, px")->capture_default_str();
  rec->add_option("--max-steps", ra.max_steps, "episode timeout, steps")->capture_default_str();
  rec->add_option("--partial-steps", ra.partial_steps,
                  "record only each episode's first N steps, marked partial (reach and grasp "
                  "end near step 110); 0: whole episodes")
      ->capture_default_str();
  rec->add_option("--expert-noise", ra.expert_noise,
                  "scale of the expert's noise (timing, positions; 0: the nominal plan, max 3)")
      ->capture_default_str();
  rec->add_flag("--no-depth", ra.no_depth, "do not record depth");
  rec->add_flag("--mp4", ra.mp4, "also write <episode>_<camera>.mp4 per camera (for viewing)");

  std::string rtask = "eraser", rsetting = "standard", rout = "sheet.png";
  uint64_t rseed = 0;
  int rsize = 64;
  auto* ren = app.add_subcommand("render", "write a contact sheet of all cameras");
  ren->add_option("--task", rtask)->capture_default_str();
  ren->add_option("--setting", rsetting)->capture_default_str();
  ren->add_option("--seed", rseed)->capture_default_str();
  ren->add_option("--size", rsize, "camera size, px")->capture_default_str();
  ren->add_option("--out", rout, "PNG file")->capture_default_str();

  std::vector<std::string> files;
  auto* ins = app.add_subcommand("inspect", "validate episode files and print their contents");
  ins->add_option("files", files, "episode .h5 files")->required();

  dds::ParticipantFlags dds_args;
  dds_args.Add(app);

  RunArgs runa;
  RobotOptions& ro = runa.robot;
  auto* run = app.add_subcommand("run", "run episodes as a DDS robot against a policy");
  run->add_option("--task", runa.task, "task, comma list or 'all'")->capture_default_str();
  run->add_option("--setting", runa.setting, "setting, comma list or 'all'")->capture_default_str();
  run->add_option("--episodes", ro.episodes, "episodes per task and setting")
      ->capture_default_str();
  run->add_option("--seed", ro.seed, "first seed")->capture_default_str();
  run->add_option("--robot-id", ro.robot_id, "key of this robot (default g1sim-<pid>)");
  run->add_option("--namespace", ro.ns,
                  "ROS 2 namespace of this robot's topics: rt/NS/wla3/... (default: the shared "
                  "rt/wla3/...)");
  run->add_option("--refill", ro.refill, "request a chunk below this fraction of one")
      ->capture_default_str();
  run->add_option("--blend", ro.blend, "overlapping chunks: latest or average")
      ->capture_default_str();
  run->add_option("--chunk-deadline-ms", ro.chunk_deadline_ms,
                  "drop chunks answering observations older than this")
      ->capture_default_str();
  run->add_option("--episode-timeout-s", ro.episode_timeout_s, "wall-clock bound per episode")
      ->capture_default_str();
  run->add_option("--max-steps", ro.max_steps, "control-step bound per episode")
      ->capture_default_str();
  run->add_option("--policy-timeout-ms", ro.policy_timeout_ms,
                  "fail when no policy answers for this long")
      ->capture_default_str();
  run->add_option("--trust-service", ro.trust_service,
                  "execute chunks only from the participant whose policy status carries this "
                  "service id (wla3-policy --service-id)");
  run->add_option("--trust-identity", ro.trust_identity,
                  "secure profile: execute chunks only from a participant authenticated as "
                  "this identity (e.g. policy-1)");
  run->add_option("--max-jump", ro.max_jump,
                  "rad: refuse a chunk whose next row moves a joint further from its state")
      ->capture_default_str();
  run->add_option("--max-step-jump", ro.max_step_jump,
                  "rad: refuse a chunk that moves a joint further between two rows")
      ->capture_default_str();
  run->add_option("--result-readers", ro.result_readers,
                  "wait for this many subscribers of episode results before starting")
      ->capture_default_str();
  run->add_option("--rate-hz", ro.rate_hz, "pace the simulation (0: as fast as chunks come)")
      ->capture_default_str();
  run->add_flag("--lockstep", ro.lockstep,
                "apply every chunk exactly --lockstep-latency steps after its request, waiting "
                "for it there (deterministic; rate 0)");
  run->add_option("--lockstep-latency", ro.lockstep_latency,
                  "steps from a request to its chunk in lockstep (1: a 30 Hz robot whose "
                  "policy answers within a period)")
      ->capture_default_str();
  run->add_option("--size", ro.render.width, "camera width and height, px")->capture_default_str();
  run->add_option("--video", ro.video_dir,
                  "write rollout videos (H.264 MP4, a third-person view beside the head camera) "
                  "of the first --video-episodes episodes of each task x setting into this "
                  "folder, as <task>_<setting>_<seed>.mp4");
  run->add_option("--video-episodes", ro.video_episodes,
                  "episodes per task x setting with a video, with --video")
      ->capture_default_str();
  run->add_option("--takeover", ro.takeover_dir,
                  "record expert takeovers (DAgger data) into this folder: at each of "
                  "--takeover-steps, the scripted expert finishes a copy "
                  "of the episode from there, as <task>_<setting>_g1_<seed>_t<step>.h5 "
                  "(needs --lockstep)");
  run->add_option("--takeover-steps", ro.takeover_steps,
                  "control steps of the takeovers, ascending, comma list")
      ->delimiter(',');
  run->add_option("--min-rate", runa.min_rate, "exit 1 if a task's success rate (%) is lower")
      ->capture_default_str();

  ExpertServeOptions so;
  auto* serve = app.add_subcommand("expert-serve", "serve the scripted expert as a DDS policy");
  serve->add_option("--noise", so.noise, "expert noise")->capture_default_str();
  serve->add_option("--horizon", so.horizon, "steps per chunk (1..30)")->capture_default_str();
  serve->add_option("--max-robots", so.max_robots, "sessions kept at once")->capture_default_str();
  serve->add_option("--service-id", so.service_id,
                    "the id announced on the policy status topic (default "
                    "expert-serve-<host>-<pid>)");
  serve->add_option("--namespace", so.ns,
                    "ROS 2 namespace whose robot topics to serve (default: the shared ones)");
  serve->add_option("--max-answers", so.max_answers, "stop after this many answers (0: never)")
      ->capture_default_str();

  std::vector<std::string> replay_files;
  ReplayOptions rpo;
  auto* rep = app.add_subcommand(
      "replay", "run recorded g1 episodes' actions through the robot loop's chunk path");
  rep->add_option("files", replay_files, "episode .h5 files (family g1)");
  rep->add_option("--refill", rpo.refill, "push a chunk below this fraction of one (as run)")
      ->capture_default_str();
  rep->add_option("--blend", rpo.blend, "overlapping chunks: latest or average (as run)")
      ->capture_default_str();
  rep->add_option("--horizon", rpo.horizon, "recorded actions per chunk (1..30)")
      ->capture_default_str();

  if (auto rc = ParseCommandLine(app, argc, argv)) return *rc;
  ro.render.height = ro.render.width;
  auto level = ParseLogLevel(log_level);
  if (!level.ok()) return Fail(level.status());
  SetLogLevel(*level);
  if (*rec) return Record(ra);
  if (*ren) return Render(rtask, rsetting, rseed, rsize, rout);
  if (*ins) return Inspect(files);
  if (*run) return Run(dds_args, runa);
  if (*serve) return Serve(dds_args, so);
  if (*rep) return Replay(replay_files, rpo);
  return 2;
}
