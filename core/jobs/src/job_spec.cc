#include "wla3/jobs/job_spec.h"

#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

namespace wla3::jobs {
namespace {

// Parsing context: the file name for error messages.
class Parser {
 public:
  Parser(std::string_view source, const PathRoots* roots) : source_(source), roots_(roots) {}

  Status Error(Code code, const YAML::Node& node, const std::string& path,
               const std::string& what) const {
    return Error(code, node.Mark(), path, what);
  }
  Status Error(Code code, const YAML::Mark& mark, const std::string& path,
               const std::string& what) const {
    std::ostringstream s;
    s << source_;
    if (!mark.is_null()) s << ":" << mark.line + 1 << ":" << mark.column + 1;
    s << ": " << (path.empty() ? "" : path + ": ") << what;
    return Status(code, s.str());
  }

  Status CheckKeys(const YAML::Node& map, const std::string& path,
                   const std::vector<std::string>& allowed) const {
    if (!map.IsMap()) return Error(Code::kInvalidArgument, map, path, "must be a mapping");
    std::set<std::string> seen;
    for (auto it = map.begin(); it != map.end(); ++it) {
      if (!it->first.IsScalar())
        return Error(Code::kInvalidArgument, it->first, path, "keys must be plain strings");
      std::string key = it->first.Scalar();
      if (key == "bin_dir")
        return Error(Code::kInvalidArgument, it->first, Join(path, key),
                     "not a job option: a worker starts the programs of its own installation "
                     "(WLA3_BIN_DIR where the worker runs, else the worker's own folder), never "
                     "ones a spec names");
      if (!seen.insert(key).second)
        return Error(Code::kInvalidArgument, it->first, Join(path, key), "duplicate key");
      bool ok = false;
      for (const auto& a : allowed) ok = ok || a == key;
      if (!ok) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        return Error(Code::kInvalidArgument, it->first, Join(path, key),
                     "unknown key (allowed: " + list + ")");
      }
    }
    return Status::Ok();
  }

  static std::string Join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  Expected<int64_t> Int(const YAML::Node& n, const std::string& path, int64_t min,
                        int64_t max) const {
    if (!n.IsScalar()) return Error(Code::kInvalidArgument, n, path, "must be an integer");
    const std::string& s = n.Scalar();
    int64_t v = 0;
    size_t used = 0;
    try {
      v = std::stoll(s, &used, 10);
    } catch (...) {
      used = 0;
    }
    if (used == 0 || used != s.size())
      return Error(Code::kInvalidArgument, n, path, "'" + s + "' is not an integer");
    if (v < min || v > max) {
      return Error(Code::kOutOfRange, n, path,
                   s + " is out of range (rule: " + std::to_string(min) + " <= " + LastKey(path) +
                       " <= " + std::to_string(max) + ")");
    }
    return v;
  }

  Expected<std::string> String(const YAML::Node& n, const std::string& path) const {
    if (!n.IsScalar()) return Error(Code::kInvalidArgument, n, path, "must be a string");
    return n.Scalar();
  }

  static std::string LastKey(const std::string& path) {
    size_t dot = path.rfind('.');
    return dot == std::string::npos ? path : path.substr(dot + 1);
  }

  // Converts a scalar to the option's type, then checks the option's rule.
  Expected<OptionValue> Option(const YAML::Node& n, const std::string& path,
                               const OptionSchema& o) const {
    if (!n.IsScalar())
      return Error(Code::kInvalidArgument, n, path,
                   "must be a scalar of type " + std::string(OptionTypeName(o.type)));
    const std::string& s = n.Scalar();
    OptionValue v;
    switch (o.type) {
      case OptionType::kInt: {
        size_t used = 0;
        int64_t x = 0;
        try {
          x = std::stoll(s, &used, 10);
        } catch (...) {
          used = 0;
        }
        if (used == 0 || used != s.size())
          return Error(Code::kInvalidArgument, n, path, "'" + s + "' is not an int");
        v = x;
        break;
      }
      case OptionType::kFloat: {
        size_t used = 0;
        double x = 0;
        try {
          x = std::stod(s, &used);
        } catch (...) {
          used = 0;
        }
        if (used == 0 || used != s.size())
          return Error(Code::kInvalidArgument, n, path, "'" + s + "' is not a number");
        v = x;
        break;
      }
      case OptionType::kBool:
        if (s == "true") {
          v = true;
        } else if (s == "false") {
          v = false;
        } else {
          return Error(Code::kInvalidArgument, n, path, "'" + s + "' is not true or false");
        }
        break;
      case OptionType::kString:
      case OptionType::kEnum:
        v = s;
        break;
    }
    Status st = o.Check(v);
    if (!st.ok()) return Error(st.code(), n, path, st.message());
    return v;
  }

  Expected<StageSpec> Stage(const YAML::Node& n, const std::string& path, const JobSpec& job) {
    WLA3_RETURN_IF_ERROR(CheckKeys(
        n, path,
        {"stage", "name", "world_size", "max_attempts", "checkpoint_interval", "options"}));
    StageSpec st;
    if (!n["stage"]) return Error(Code::kInvalidArgument, n, path, "missing required key 'stage'");
    WLA3_ASSIGN_OR_RETURN(st.kind, String(n["stage"], Join(path, "stage")));
    const StageSchema* schema = FindStageSchema(st.kind);
    if (schema == nullptr) {
      std::string known;
      for (const auto& s : AllStageSchemas()) known += (known.empty() ? "" : ", ") + s.kind;
      return Error(Code::kNotFound, n["stage"], Join(path, "stage"),
                   "unknown stage '" + st.kind + "' (known: " + known + ")");
    }
    st.name = st.kind;
    if (n["name"]) {
      WLA3_ASSIGN_OR_RETURN(st.name, String(n["name"], Join(path, "name")));
      if (!std::regex_match(st.name, std::regex("[a-z0-9_.-]{1,64}")))
        return Error(Code::kInvalidArgument, n["name"], Join(path, "name"),
                     "'" + st.name + "' breaks the rule [a-z0-9_.-]{1,64}");
    }
    st.world = {schema->default_world_min, schema->default_world_max};
    if (const YAML::Node w = n["world_size"]) {
      std::string wp = Join(path, "world_size");
      if (w.IsScalar()) {
        WLA3_ASSIGN_OR_RETURN(int64_t v, Int(w, wp, 1, kMaxWorldSize));
        st.world = {int(v), int(v)};
      } else if (w.IsMap()) {
        WLA3_RETURN_IF_ERROR(CheckKeys(w, wp, {"min", "max"}));
        if (!w["min"] || !w["max"])
          return Error(Code::kInvalidArgument, w, wp, "needs both 'min' and 'max'");
        WLA3_ASSIGN_OR_RETURN(int64_t lo, Int(w["min"], Join(wp, "min"), 1, kMaxWorldSize));
        WLA3_ASSIGN_OR_RETURN(int64_t hi, Int(w["max"], Join(wp, "max"), 1, kMaxWorldSize));
        if (lo > hi)
          return Error(Code::kOutOfRange, w, wp,
                       "min " + std::to_string(lo) + " > max " + std::to_string(hi) +
                           " (rule: 1 <= min <= max <= " + std::to_string(kMaxWorldSize) + ")");
        st.world = {int(lo), int(hi)};
      } else {
        return Error(Code::kInvalidArgument, w, wp,
                     "must be an integer or a mapping {min: N, max: M}");
      }
    }
    st.max_attempts = job.max_attempts;
    if (n["max_attempts"]) {
      WLA3_ASSIGN_OR_RETURN(int64_t v,
                            Int(n["max_attempts"], Join(path, "max_attempts"), 1, kMaxAttempts));
      st.max_attempts = int(v);
    }
    st.checkpoint_interval = job.checkpoint_interval;
    if (n["checkpoint_interval"]) {
      WLA3_ASSIGN_OR_RETURN(
          st.checkpoint_interval,
          Int(n["checkpoint_interval"], Join(path, "checkpoint_interval"), 0, int64_t{1} << 40));
    }
    // Options: every key must be in the schema; absent ones take the preset's default.
    const YAML::Node opts = n["options"];
    std::string op = Join(path, "options");
    if (opts && !opts.IsNull()) {
      std::vector<std::string> names;
      for (const auto& o : schema->options) names.push_back(o.name);
      WLA3_RETURN_IF_ERROR(CheckKeys(opts, op, names));
    }
    for (const auto& o : schema->options) {
      if (opts && opts.IsMap() && opts[o.name]) {
        WLA3_ASSIGN_OR_RETURN(OptionValue v, Option(opts[o.name], Join(op, o.name), o));
        if (o.path) {
          if (Status s = CheckPathOption(std::get<std::string>(v), roots_); !s.ok())
            return Error(Code::kInvalidArgument, opts[o.name], Join(op, o.name), s.message());
        }
        st.options.Set(o.name, std::move(v));
      } else {
        st.options.Set(o.name, o.DefaultFor(job.preset));
      }
    }
    if (schema->check) {
      if (std::string problem = schema->check(st.options); !problem.empty())
        return Error(Code::kInvalidArgument, opts ? opts : n, op, problem);
    }
    return st;
  }

  Expected<JobSpec> Job(const YAML::Node& root) {
    if (!root.IsDefined() || root.IsNull())
      return Error(Code::kInvalidArgument, YAML::Mark::null_mark(), "", "the spec is empty");
    WLA3_RETURN_IF_ERROR(CheckKeys(root, "",
                                   {"version", "name", "preset", "seed", "max_attempts",
                                    "checkpoint_interval", "datasets", "pipeline"}));
    JobSpec job;
    if (!root["version"])
      return Error(Code::kInvalidArgument, root, "", "missing required key 'version' (use 1)");
    WLA3_ASSIGN_OR_RETURN(int64_t version,
                          Int(root["version"], "version", kJobSpecVersion, kJobSpecVersion));
    job.version = int(version);
    if (!root["name"])
      return Error(Code::kInvalidArgument, root, "", "missing required key 'name'");
    WLA3_ASSIGN_OR_RETURN(job.name, String(root["name"], "name"));
    if (!std::regex_match(job.name, std::regex("[a-z0-9_.-]{1,64}")))
      return Error(Code::kInvalidArgument, root["name"], "name",
                   "'" + job.name + "' breaks the rule [a-z0-9_.-]{1,64}");
    if (root["preset"]) {
      WLA3_ASSIGN_OR_RETURN(job.preset, String(root["preset"], "preset"));
      bool known = false;
      for (const auto& p : KnownPresets()) known = known || p == job.preset;
      if (!known)
        return Error(Code::kOutOfRange, root["preset"], "preset",
                     "'" + job.preset + "' is not a preset (rule: one of: tiny, small, paper)");
    }
    if (root["seed"]) {
      WLA3_ASSIGN_OR_RETURN(int64_t seed, Int(root["seed"], "seed", 0, INT64_MAX));
      job.seed = uint64_t(seed);
    }
    if (root["max_attempts"]) {
      WLA3_ASSIGN_OR_RETURN(int64_t v, Int(root["max_attempts"], "max_attempts", 1, kMaxAttempts));
      job.max_attempts = int(v);
    }
    if (root["checkpoint_interval"]) {
      WLA3_ASSIGN_OR_RETURN(
          job.checkpoint_interval,
          Int(root["checkpoint_interval"], "checkpoint_interval", 0, int64_t{1} << 40));
    }
    if (const YAML::Node d = root["datasets"]) {
      if (!d.IsNull()) {
        if (!d.IsMap())
          return Error(Code::kInvalidArgument, d, "datasets", "must be a mapping name: path");
        for (auto it = d.begin(); it != d.end(); ++it) {
          WLA3_ASSIGN_OR_RETURN(std::string key, String(it->first, "datasets"));
          if (!std::regex_match(key, std::regex("[a-z0-9_.-]{1,64}")))
            return Error(Code::kInvalidArgument, it->first, "datasets." + key,
                         "dataset name breaks the rule [a-z0-9_.-]{1,64}");
          WLA3_ASSIGN_OR_RETURN(std::string value, String(it->second, "datasets." + key));
          if (value.empty())
            return Error(Code::kInvalidArgument, it->second, "datasets." + key,
                         "path must not be empty");
          job.datasets[key] = value;
        }
      }
    }
    const YAML::Node p = root["pipeline"];
    if (!p) return Error(Code::kInvalidArgument, root, "", "missing required key 'pipeline'");
    if (!p.IsSequence())
      return Error(Code::kInvalidArgument, p, "pipeline", "must be a list of stages");
    if (p.size() < 1 || p.size() > size_t(kMaxPipelineStages))
      return Error(Code::kOutOfRange, p, "pipeline",
                   std::to_string(p.size()) +
                       " stages (rule: 1 <= stages <= " + std::to_string(kMaxPipelineStages) + ")");
    std::set<std::string> names;
    for (size_t i = 0; i < p.size(); ++i) {
      std::string path = "pipeline[" + std::to_string(i) + "]";
      WLA3_ASSIGN_OR_RETURN(StageSpec st, Stage(p[i], path, job));
      if (!names.insert(st.name).second)
        return Error(Code::kInvalidArgument, p[i], path + ".name",
                     "stage name '" + st.name + "' is used twice (rule: names are unique)");
      job.pipeline.push_back(std::move(st));
    }
    return job;
  }

 private:
  std::string source_;
  const PathRoots* roots_;  // null: absolute paths are not judged
};

}  // namespace

Expected<JobSpec> ParseJobSpec(std::string_view yaml, std::string_view source_name,
                               const PathRoots* roots) {
  Parser parser(source_name, roots);
  if (yaml.size() > kMaxJobSpecBytes)
    return parser.Error(Code::kOutOfRange, YAML::Mark::null_mark(), "",
                        "spec is " + std::to_string(yaml.size()) +
                            " bytes (rule: <= " + std::to_string(kMaxJobSpecBytes) + ")");
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml));
  } catch (const YAML::Exception& e) {
    return parser.Error(Code::kInvalidArgument, e.mark, "", "YAML syntax: " + e.msg);
  }
  try {
    return parser.Job(root);
  } catch (const YAML::Exception& e) {
    // yaml-cpp throws on some malformed structures (e.g. aliases of odd nodes).
    return parser.Error(Code::kInvalidArgument, e.mark, "", "YAML: " + e.msg);
  }
}

Expected<JobSpec> LoadJobSpecFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::IoError(path + ": cannot open the job spec for reading");
  std::ostringstream s;
  s << in.rdbuf();
  return ParseJobSpec(s.str(), path);
}

}  // namespace wla3::jobs
