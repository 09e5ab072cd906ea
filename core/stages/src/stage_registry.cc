#include "wla3/stages/stage_registry.h"

#include "wla3/stages/annotate_stage.h"
#include "wla3/stages/doctor.h"
#include "wla3/stages/eval_stage.h"
#include "wla3/stages/gpm_mid_stage.h"
#include "wla3/stages/gpm_post_stage.h"
#include "wla3/stages/lacwm_stage.h"
#include "wla3/stages/probe_stage.h"
#include "wla3/stages/record_stage.h"
#include "wla3/stages/regress_stage.h"
#include "wla3/stages/wlam_stage.h"

namespace wla3::stages {

const StageRegistry& StageRegistry::Builtin() {
  static const StageRegistry* registry = [] {
    auto* r = new StageRegistry();
    RegisterBuiltinStages(*r);
    return r;
  }();
  return *registry;
}

Status StageRegistry::Register(const std::string& kind, StageFactory factory) {
  std::lock_guard<std::mutex> lock(mu_);
  if (factories_.count(kind))
    return Status::AlreadyExists("stage kind " + kind + " registered twice");
  factories_[kind] = std::move(factory);
  return Status::Ok();
}

Expected<std::unique_ptr<Stage>> StageRegistry::Create(const std::string& kind) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = factories_.find(kind);
  if (it == factories_.end())
    return Status::NotFound("no stage implementation for kind '" + kind + "' in this worker");
  return it->second();
}

std::vector<std::string> StageRegistry::Kinds() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::string> out;
  for (const auto& [k, f] : factories_) out.push_back(k);
  return out;
}

void RegisterBuiltinStages(StageRegistry& registry) {
  // One line per stage kind; keep in step with core/jobs/src/stage_schemas.cc.
  (void)registry.Register("doctor", [] { return MakeDoctorStage(); });
  (void)registry.Register("wlam", [] { return MakeWlamStage(); });
  (void)registry.Register("annotate", [] { return MakeAnnotateStage(); });
  (void)registry.Register("probe", [] { return MakeProbeStage(); });
  (void)registry.Register("lacwm", [] { return MakeLacwmStage(); });
  (void)registry.Register("gpm_mid", [] { return MakeGpmMidStage(); });
  (void)registry.Register("gpm_post", [] { return MakeGpmPostStage(); });
  (void)registry.Register("eval", [] { return MakeEvalStage(); });
  (void)registry.Register("record", [] { return MakeRecordStage(); });
  (void)registry.Register("regress", [] { return MakeRegressStage(); });
}

}  // namespace wla3::stages
