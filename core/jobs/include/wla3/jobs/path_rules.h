// Where a job's path options (OptionSchema::path: data, checkpoints, annotations...) may
// point: inside the job's own artifact folder, or inside a data root that the coordinator
// and each worker were started with (--data-root, repeatable). A spec cannot make a
// worker read /etc, /proc or another user's files with the worker's rights.
//
//   At submit (ParseJobSpec with roots):  CheckPathOption(value, roots)
//   At the worker, before the stage runs: CheckResolvedPath(resolved, job_dir, roots)
//
// The submit check is lexical for relative paths (they name the job's artifacts, which
// do not exist yet) and resolves symlinks for absolute ones; the worker's check
// resolves every symlink (realpath of the longest existing prefix), so a link inside
// the artifacts that points out is refused where it would be followed.
#pragma once

#include <string>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::jobs {

struct PathRoots {
  // Absolute folders whose contents any job may name by absolute path. Empty: absolute
  // paths are refused.
  std::vector<std::string> data_roots;
};

// OK, or InvalidArgument stating the rule `value` (one path, or several comma-separated)
// breaks (no location; the caller adds the option's file:line:column). Relative values
// are resolved against a stage folder of the job ("<job>/<index>-<stage>/") and must stay
// inside the job's folder. `roots` null: absolute values are not judged (offline
// validation, which does not know the coordinator's roots).
Status CheckPathOption(const std::string& value, const PathRoots* roots);

// OK when `resolved` (absolute), with its symlinks followed, lies inside `job_dir` or a
// data root; InvalidArgument naming the path, where it leads and the roots otherwise.
Status CheckResolvedPath(const std::string& resolved, const std::string& job_dir,
                         const PathRoots& roots);

}  // namespace wla3::jobs
