// wla3_bench_g1sim: control steps per second of the simulator on the calling thread, with
// the three cameras (RGB + depth) rendered every step at --size, following the
// scripted expert's plan; and the same with physics only.
//   wla3_bench_g1sim [--size 64] [--steps 300] [--task eraser]
// Prints "render_steps_per_s=... render_steps_per_cpu_s=... physics_steps_per_s=...
// plan_ms=...": wall-clock rates, and steps per second of process CPU time (all threads,
// llvmpipe's included), which is what one dedicated core would do on a loaded machine.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>

#include "wla3/g1sim/expert.h"
#include "wla3/g1sim/renderer.h"
#include "wla3/g1sim/scene.h"
#include "wla3/g1sim/sim.h"

using namespace wla3::g1sim;
using Clock = std::chrono::steady_clock;

static double CpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char** argv) {
  int size = 64, steps = 300;
  std::string task_name = "eraser";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--size"))
      size = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--steps"))
      steps = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--task"))
      task_name = argv[i + 1];
    else {
      std::fprintf(stderr, "usage: wla3_bench_g1sim [--size N] [--steps N] [--task T]\n");
      return 2;
    }
  }
  auto task = ParseTask(task_name);
  if (!task.ok() || size < 8 || steps < 1) {
    std::fprintf(stderr, "wla3_bench_g1sim: bad arguments\n");
    return 2;
  }
  SimOptions so;
  so.model.render_width = so.model.render_height = size;
  auto sim = Sim::Create(MakeScene(*task, Setting::kStandard, Family::kG1, 0), so);
  if (!sim.ok()) return 1;
  for (int i = 0; i < 5; ++i) (*sim)->Step((*sim)->HomeAction());
  const auto p0 = Clock::now();
  auto expert = Expert::Plan(**sim, {});
  const double plan_ms = std::chrono::duration<double, std::milli>(Clock::now() - p0).count();
  if (!expert.ok()) return 1;
  RenderOptions ro;
  ro.width = ro.height = size;
  auto renderer = Renderer::Create(**sim, ro);
  if (!renderer.ok()) return 1;
  CameraFrame frame;
  size_t checksum = 0;
  auto t0 = Clock::now();
  const double c0 = CpuSeconds();
  for (int t = 0; t < steps; ++t) {
    for (const auto& cam : CameraNames()) {
      if (!(*renderer)->Render(cam, Family::kG1, &frame).ok()) return 1;
      checksum += frame.rgb[frame.rgb.size() / 2] + frame.depth_mm[frame.depth_mm.size() / 2];
    }
    (*sim)->Step((*expert)->At(t).action);
  }
  const double render_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const double render_cpu_s = CpuSeconds() - c0;
  (*sim)->Reset();
  for (int i = 0; i < 5; ++i) (*sim)->Step((*sim)->HomeAction());
  t0 = Clock::now();
  for (int t = 0; t < steps; ++t) (*sim)->Step((*expert)->At(t).action);
  const double physics_s = std::chrono::duration<double>(Clock::now() - t0).count();
  std::printf(
      "render_steps_per_s=%.1f render_steps_per_cpu_s=%.1f physics_steps_per_s=%.1f "
      "plan_ms=%.0f size=%d steps=%d checksum=%zu\n",
      steps / render_s, steps / render_cpu_s, steps / physics_s, plan_ms, size, steps, checksum);
  return 0;
}
