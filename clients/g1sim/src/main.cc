// wla3-g1sim: the G1 simulator's command line.
//   record       scripted-expert episodes to HDF5 (parallel worker processes)
//   render       a PNG contact sheet of every camera for one task and setting
//   inspect      validate episode files and print what they hold
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <iostream>

#include "wla3/common/build_info.h"
#include "wla3/common/log.h"
#include "wla3/data/episode.h"
#include "wla3/g1sim/recorder.h"

using namespace wla3;
using namespace wla3::g1sim;

namespace {

int Fail(const Status& s) {
  std::cerr << "wla3-g1sim: " << s.ToString() << "\n";
  return 2;
}

struct RecordArgs {
  std::string task = "eraser", setting = "standard", family = "g1", out = "episodes";
  int episodes = 1, jobs = 1, size = 64, max_steps = 450;
  uint64_t seed = 0;
  bool no_depth = false;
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
      std::cout << "episode " << path << " task " << TaskName(all[i].task) << " setting "
                << SettingName(all[i].setting) << " seed " << all[i].seed << " success "
                << (r->success ? 1 : 0) << " steps " << r->steps << std::endl;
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
                << (a.success ? 1 : 0) << "\n  instruction: " << a.instruction << "\n";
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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wla3-g1sim: the simulated AgiBot G1 tabletop (tasks, expert, recording)"};
  app.set_version_flag("--version", VersionString("wla3-g1sim"));
  app.require_subcommand(1);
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
  rec->add_flag("--no-depth", ra.no_depth, "do not record depth");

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

  CLI11_PARSE(app, argc, argv);
  auto level = ParseLogLevel(log_level);
  if (!level.ok()) return Fail(level.status());
  SetLogLevel(*level);
  if (*rec) return Record(ra);
  if (*ren) return Render(rtask, rsetting, rseed, rsize, rout);
  if (*ins) return Inspect(files);
  return 2;
}
