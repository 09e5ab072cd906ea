#include "wla3/jobs/spec_overrides.h"

#include <yaml-cpp/yaml.h>

#include <set>

namespace wla3::jobs {
namespace {

bool IsIndex(const std::string& s) {
  return !s.empty() && s.size() < 4 && s.find_first_not_of("0123456789") == std::string::npos;
}

// The name a stage answers to: its `name`, else its kind.
std::string StageName(const YAML::Node& stage) {
  if (stage.IsMap() && stage["name"] && stage["name"].IsScalar()) return stage["name"].Scalar();
  if (stage.IsMap() && stage["stage"] && stage["stage"].IsScalar()) return stage["stage"].Scalar();
  return "";
}

}  // namespace

Expected<std::string> ApplySpecOverrides(std::string_view yaml,
                                         const std::vector<std::string>& overrides) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml));
  } catch (const YAML::Exception& e) {
    return Status::InvalidArgument("--set: the spec is not YAML: " + std::string(e.what()));
  }
  if (overrides.empty()) return std::string(yaml);
  if (!root.IsMap()) return Status::InvalidArgument("--set: the spec is not a YAML mapping");
  static const std::set<std::string> kStageKeys = {"world_size", "max_attempts",
                                                   "checkpoint_interval"};
  for (const std::string& o : overrides) {
    const size_t eq = o.find('=');
    const std::string path = o.substr(0, eq);
    if (eq == std::string::npos || eq == 0 || path.back() == '.' || path.front() == '.')
      return Status::InvalidArgument("--set '" + o +
                                     "': expected KEY=VALUE or STAGE.KEY=VALUE (e.g. "
                                     "gpm_mid.steps=600)");
    YAML::Node value;
    try {
      value = YAML::Load(o.substr(eq + 1));
    } catch (const YAML::Exception& e) {
      return Status::InvalidArgument("--set '" + o + "': the value is not YAML (" +
                                     e.msg + ")");
    }
    const size_t dot = path.find('.');
    if (dot == std::string::npos) {
      root[path] = value;
      continue;
    }
    const std::string stage = path.substr(0, dot), key = path.substr(dot + 1);
    YAML::Node pipeline = root["pipeline"];
    if (!pipeline || !pipeline.IsSequence())
      return Status::InvalidArgument("--set '" + o + "': the spec has no pipeline list");
    std::string names;
    YAML::Node target;
    bool found = false;
    for (size_t i = 0; i < pipeline.size(); ++i) {
      const std::string name = StageName(pipeline[i]);
      names += (names.empty() ? "" : ", ") + std::to_string(i) + " " + name;
      if (!found && (name == stage || (IsIndex(stage) && std::stoul(stage) == i))) {
        target = pipeline[i];
        found = true;
      }
    }
    if (!found || !target.IsMap())
      return Status::InvalidArgument("--set '" + o + "': the pipeline has no stage '" + stage +
                                     "' (its stages: " + names + ")");
    if (kStageKeys.count(key)) {
      target[key] = value;
    } else {
      if (!target["options"] || target["options"].IsNull()) target["options"] = YAML::Node();
      target["options"][key] = value;
    }
  }
  YAML::Emitter out;
  out << root;
  if (!out.good()) return Status::Internal("--set: could not write the spec back: " +
                                           out.GetLastError());
  return std::string(out.c_str()) + "\n";
}

}  // namespace wla3::jobs
