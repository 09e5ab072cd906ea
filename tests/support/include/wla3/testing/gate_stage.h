// A stage for tests that does what the test says, registered under a real stage kind
// (so specs validate): it reports progress, checkpoints at a chosen step, then blocks
// until released, cancelled, or told to fail. Header-only.
//
//   auto gate = std::make_shared<GateState>();
//   stages::StageRegistry reg;
//   RegisterGateStage(reg, "doctor", gate);
//   ... gate->Release();          // every running and future attempt finishes
#pragma once

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "wla3/stages/stage_registry.h"

namespace wla3::testing {

struct GateState {
  std::atomic<bool> released{false};
  std::atomic<bool> fail{false};  // finish with an error instead of a result
  std::atomic<bool> deaf{false};  // ignore the token: a stage stuck in a call that never returns
  std::atomic<int> started{0};    // attempts that began Run()
  std::atomic<int> cancelled{0};  // attempts that saw their token
  int64_t total = 10;
  int64_t checkpoint_at = 3;  // rank 0 checkpoints after this step
  std::mutex mu;
  std::vector<stages::StageAttempt> attempts;  // as each Run() saw it

  void Release() { released = true; }
  std::vector<stages::StageAttempt> Seen() {
    std::lock_guard<std::mutex> lock(mu);
    return attempts;
  }
};

class GateStage final : public stages::Stage {
 public:
  explicit GateStage(std::shared_ptr<GateState> s) : s_(std::move(s)) {}
  Expected<std::string> Run(stages::StageContext& ctx) override {
    {
      std::lock_guard<std::mutex> lock(s_->mu);
      s_->attempts.push_back(ctx.attempt);
    }
    ++s_->started;
    int64_t step = ctx.attempt.resume_step;
    for (; step < s_->checkpoint_at && step < s_->total; ++step)
      ctx.reporter->Progress(step + 1, s_->total, {{"step", double(step + 1)}});
    if (ctx.attempt.rank == 0 && step == s_->checkpoint_at) {
      auto dir = ctx.CheckpointPath(step);
      if (!dir.ok()) return dir.status();
      ctx.reporter->Checkpoint(step, *dir);
    }
    while (!s_->released) {
      if (!s_->deaf && ctx.cancel->cancelled()) {
        ++s_->cancelled;
        return Status::Cancelled("gate cancelled");
      }
      if (s_->fail) return Status::Internal("gate told to fail");
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (s_->fail) return Status::Internal("gate told to fail");
    for (; step < s_->total; ++step) ctx.reporter->Progress(step + 1, s_->total, {});
    return std::string("{\"resumed_from\":" + std::to_string(ctx.attempt.resume_step) + "}");
  }

 private:
  std::shared_ptr<GateState> s_;
};

inline void RegisterGateStage(stages::StageRegistry& registry, const std::string& kind,
                              std::shared_ptr<GateState> state) {
  (void)registry.Register(kind, [state] { return std::make_unique<GateStage>(state); });
}

}  // namespace wla3::testing
