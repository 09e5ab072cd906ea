// The registry of stage implementations by kind: the worker makes each assigned stage
// from it (StageRegistry::Builtin(), or a registry of its own in tests, which add stages
// such as a gate stage beside the built-in ones).
//
// Why apart from stage.h: the registry knows every stage, and every stage includes
// stage.h; in one header the two made every stage depend on every other.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/stages/stage.h"

namespace wla3::stages {

using StageFactory = std::function<std::unique_ptr<Stage>()>;

// Stage implementations by kind. Thread-safe.
class StageRegistry {
 public:
  // The registry with every stage built into wla3 (see RegisterBuiltinStages).
  static const StageRegistry& Builtin();
  // AlreadyExists if `kind` is registered.
  Status Register(const std::string& kind, StageFactory factory);
  // NotFound ("no stage implementation for kind 'x' in this worker") if unknown.
  Expected<std::unique_ptr<Stage>> Create(const std::string& kind) const;
  std::vector<std::string> Kinds() const;

 private:
  mutable std::mutex mu_;
  std::map<std::string, StageFactory> factories_;
};

// Adds every built-in stage (doctor, ...). Each kind here must have a schema in
// core/jobs (jobs::FindStageSchema) and vice versa; a unit test checks both ways.
void RegisterBuiltinStages(StageRegistry& registry);

}  // namespace wla3::stages
