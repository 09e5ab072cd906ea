#include "job_views.h"

#include <algorithm>
#include <cmath>
#include <ostream>
#include <sstream>

#include "wla3/cli/output.h"

namespace wla3::cli::views {

json Parse(const std::string& text) {
  json j = json::parse(text, nullptr, false);
  return j.is_discarded() ? json::object() : j;
}

std::string Str(const json& j, const char* key, const std::string& def) {
  if (!j.is_object() || !j.contains(key)) return def;
  const json& v = j[key];
  if (v.is_string()) return v.get<std::string>();
  if (v.is_null()) return def;
  return v.dump();
}

int64_t Int(const json& j, const char* key, int64_t def) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return def;
  return j[key].get<int64_t>();
}

// A table cell or a progress metric: strings as they are, numbers by FormatNumber.
std::string Cell(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_integer()) return std::to_string(v.get<int64_t>());
  if (v.is_number()) return FormatNumber(v.get<double>());
  if (v.is_null()) return "-";
  return v.dump();
}

std::string Duration(double secs) {
  if (!std::isfinite(secs) || secs < 0) return "?";
  int64_t s = int64_t(secs + 0.5);
  std::ostringstream o;
  if (s >= 3600)
    o << s / 3600 << "h" << (s % 3600) / 60 << "m";
  else if (s >= 60)
    o << s / 60 << "m" << s % 60 << "s";
  else
    o << s << "s";
  return o.str();
}

std::string MetricsText(const json& m) {
  std::string out;
  if (!m.is_object()) return out;
  for (auto it = m.begin(); it != m.end(); ++it) {
    out += (out.empty() ? "" : " ") + it.key() + "=" + Cell(it.value());
  }
  return out;
}

// The result of each stage: a table when it has rows per rank.
void PrintResult(std::ostream& out, const json& result) {
  if (!result.is_object() || !result.contains("stages") || !result["stages"].is_array()) return;
  for (const auto& st : result["stages"]) {
    const json& r = st.contains("result") ? st["result"] : json();
    if (!r.is_object() || !r.contains("ranks") || !r["ranks"].is_array() || r["ranks"].empty())
      continue;
    out << "result of stage " << Str(st, "name") << " (" << Str(r, "attempt") << "):\n";
    std::vector<std::string> header;
    for (const auto& row : r["ranks"])
      for (auto it = row.begin(); it != row.end(); ++it)
        if (std::find(header.begin(), header.end(), it.key()) == header.end())
          header.push_back(it.key());
    std::vector<std::vector<std::string>> rows;
    for (const auto& row : r["ranks"]) {
      std::vector<std::string> cells;
      for (const auto& h : header) cells.push_back(row.contains(h) ? Cell(row[h]) : "-");
      rows.push_back(cells);
    }
    out << RenderTable(header, rows);
  }
}

// The exit code for a reply the coordinator refused (ControlReplyMsg::code).
int ExitCodeForReply(const std::string& code) {
  if (code == "unavailable" || code == "timeout") return kExitUnavailable;
  if (code == "internal") return kExitInternal;
  return kExitRefused;
}

int ExitForJobState(const std::string& state) {
  if (state == "succeeded") return kExitOk;
  if (state == "cancelled") return kExitJobCancelled;
  return kExitJobFailed;
}

}  // namespace wla3::cli::views
