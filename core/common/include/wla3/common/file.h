// Whole-file reads and atomic writes, for the small files wla3 keeps beside its
// artifacts (annotations, reports, specs).
//
//   WLA3_RETURN_IF_ERROR(WriteFileAtomic(dir + "/report.json", text));
//   WLA3_ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
#pragma once

#include <string>

#include "wla3/common/status.h"

namespace wla3 {

// Writes `data` to `path` atomically: a temporary file beside it ("<path>.tmp.<pid>"),
// fsync, rename. A crash never leaves a partial file under `path`. IoError names the
// file and the system's reason.
Status WriteFileAtomic(const std::string& path, const std::string& data);
// The whole file. NotFound when it cannot be opened.
Expected<std::string> ReadFile(const std::string& path);

}  // namespace wla3
