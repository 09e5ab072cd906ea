// `wla3 metrics JOB`: a job's metric history per stage, as the coordinator keeps it
// (rank 0's reported metrics, bounded per stage; docs/cli.md), as tables, CSV or JSON.
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "wla3/cli/cli.h"

namespace wla3::cli {
namespace {

using json = nlohmann::ordered_json;

// 4 significant digits for a table; integers as they are.
std::string Short(const json& v) {
  if (v.is_number_integer()) return std::to_string(v.get<int64_t>());
  if (!v.is_number()) return v.is_null() ? "-" : v.is_string() ? v.get<std::string>() : v.dump();
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v.get<double>());
  return buf;
}

// Full precision for CSV; an absent value is an empty cell.
std::string Exact(const json& v) {
  if (v.is_null()) return "";
  if (v.is_number_integer()) return std::to_string(v.get<int64_t>());
  if (!v.is_number()) return v.is_string() ? v.get<std::string>() : v.dump();
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v.get<double>());
  return buf;
}

bool AllDigits(const std::string& s) {
  return !s.empty() && s.size() < 8 && s.find_first_not_of("0123456789") == std::string::npos;
}

// The metric names of the rows, sorted.
std::vector<std::string> Keys(const json& stages) {
  std::set<std::string> keys;
  for (const json& st : stages)
    for (const json& r : st["rows"])
      for (auto it = r["metrics"].begin(); it != r["metrics"].end(); ++it) keys.insert(it.key());
  return {keys.begin(), keys.end()};
}

}  // namespace

bool Cli::FetchMetrics(const std::string& job_id, const std::string& stage, int limit,
                       std::string* body_text, int* code) {
  jobs::ControlRequestMsg req;
  req.op = jobs::kOpMetrics;
  req.job_id = job_id;
  json args = {{"limit", limit}};
  // A stage given by index is filtered by the coordinator, one given by name here.
  if (AllDigits(stage)) args["stage"] = std::stoi(stage);
  req.args_json = args.dump();
  jobs::ControlReplyMsg rep;
  if (!Request(req, &rep, code)) return false;
  json body = json::parse(rep.body_json, nullptr, false);
  if (body.is_discarded() || !body.contains("stages") || !body["stages"].is_array()) {
    err_ << "wla3: the coordinator's metrics reply is not the expected JSON\n";
    *code = kExitInternal;
    return false;
  }
  json stages = json::array();
  std::string names;
  for (const json& st : body["stages"]) {
    names += (names.empty() ? "" : ", ") + st.value("name", std::string());
    if (stage.empty() || AllDigits(stage) || st.value("name", std::string()) == stage)
      stages.push_back(st);
  }
  if (stages.empty()) {
    err_ << "wla3: " << job_id << " has no stage named '" << stage << "' (its stages: " << names
         << ")\n";
    *code = kExitRefused;
    return false;
  }
  body["stages"] = stages;
  *body_text = body.dump();
  return true;
}

int Cli::Metrics(const std::string& job_id, const std::string& stage, bool csv, int limit) {
  std::string text;
  int code = 0;
  if (!FetchMetrics(job_id, stage, limit, &text, &code)) return code;
  const json body = json::parse(text);
  const json& stages = body["stages"];
  if (options_.json) {
    out_ << body.dump(2) << "\n";
    return kExitOk;
  }
  const std::vector<std::string> keys = Keys(stages);
  if (csv) {
    out_ << "stage,step,time_ms";
    for (const std::string& k : keys) out_ << "," << k;
    out_ << "\n";
    for (const json& st : stages)
      for (const json& r : st["rows"]) {
        out_ << st.value("name", std::string()) << "," << Exact(r["step"]) << ","
             << Exact(r["time_ms"]);
        for (const std::string& k : keys)
          out_ << "," << Exact(r["metrics"].contains(k) ? r["metrics"][k] : json());
        out_ << "\n";
      }
    return kExitOk;
  }
  for (const json& st : stages) {
    const json& rows = st["rows"];
    out_ << "stage " << st.value("index", 0) << " " << st.value("name", std::string()) << " ("
         << st.value("kind", std::string()) << ", " << st.value("state", std::string())
         << "): " << st.value("rows_kept", int64_t{0}) << " rows kept";
    if (int64_t(rows.size()) < st.value("rows_kept", int64_t{0}))
      out_ << ", " << rows.size() << " shown";
    out_ << "\n";
    if (rows.empty()) {
      out_ << "  no metrics reported yet\n";
      continue;
    }
    // Only this stage's metric names become its columns.
    const std::vector<std::string> own = Keys(json::array({st}));
    std::string unit = st.value("unit", std::string());
    std::vector<std::string> header = {unit.empty() ? "step" : unit, "elapsed_s"};
    header.insert(header.end(), own.begin(), own.end());
    const int64_t t0 = rows.front().value("time_ms", int64_t{0});
    std::vector<std::vector<std::string>> cells;
    for (const json& r : rows) {
      std::vector<std::string> line = {
          Short(r["step"]), Short(json(double(r.value("time_ms", int64_t{0}) - t0) / 1000.0))};
      for (const std::string& k : own)
        line.push_back(Short(r["metrics"].contains(k) ? r["metrics"][k] : json()));
      cells.push_back(std::move(line));
    }
    out_ << RenderTable(header, cells);
  }
  return kExitOk;
}

}  // namespace wla3::cli
