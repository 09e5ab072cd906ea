// Reading the coordinator's JSON replies for the CLI's commands (private to the CLI):
// fields with defaults, a value as a table cell, a duration, a metrics line, the result
// table of each stage, and the exit code of a refusal or of a job's final state.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>

#include <nlohmann/json.hpp>

namespace wla3::cli::views {

using json = nlohmann::ordered_json;

// `text` parsed; an empty object when it is not JSON.
json Parse(const std::string& text);
// j[key] as text (a string as it is, anything else as JSON); `def` when absent or null.
std::string Str(const json& j, const char* key, const std::string& def = "");
// j[key] when it is a number, else `def`.
int64_t Int(const json& j, const char* key, int64_t def = 0);
// A table cell or a progress metric: strings as they are, numbers by FormatNumber.
std::string Cell(const json& v);
// "1h2m", "3m4s", "5s"; "?" when negative or not finite.
std::string Duration(double secs);
// "key=value key=value" of a metrics object.
std::string MetricsText(const json& m);
// The result of each stage: a table when it has rows per rank.
void PrintResult(std::ostream& out, const json& result);
// The exit code for a reply the coordinator refused (ControlReplyMsg::code).
int ExitCodeForReply(const std::string& code);
// The exit code of `wla3 watch` for a job that ended in `state`.
int ExitForJobState(const std::string& state);

}  // namespace wla3::cli::views
