// How the `wla3` CLI speaks to its user (cli.h and every command): its exit codes, and
// the numbers, tables and progress bars it prints. Exit codes (docs/cli.md):
//
//   0  success (watch: the job succeeded)
//   1  watch: the job failed
//   2  watch: the job was cancelled
//   3  no coordinator reachable, or it stopped answering (Unavailable, Timeout)
//   4  refused: bad spec, unknown job, wrong state (InvalidArgument, NotFound, ...)
//   5  internal error
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitJobFailed = 1;
inline constexpr int kExitJobCancelled = 2;
inline constexpr int kExitUnavailable = 3;
inline constexpr int kExitRefused = 4;
inline constexpr int kExitInternal = 5;

// The exit code for a failed request.
int ExitCodeFor(const Status& status);

// A number as the CLI shows it: whole numbers as integers, others to 4 significant
// digits (0.0004213, 2.5e-05, 1235), so small losses do not read as 0.0.
std::string FormatNumber(double x);
// `line` cut to `columns` characters, ending in "..." when cut; `columns` <= 3: as is.
std::string FitToWidth(const std::string& line, int columns);

// Renders rows under a header as aligned columns (two spaces apart).
std::string RenderTable(const std::vector<std::string>& header,
                        const std::vector<std::vector<std::string>>& rows);
// "[#####-----]" of `width` cells for done/total.
std::string ProgressBar(int64_t done, int64_t total, int width);

}  // namespace wla3::cli
