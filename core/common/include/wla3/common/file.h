// Whole-file reads and atomic writes, for the small files wla3 keeps beside its
// artifacts (annotations, reports, specs); the liveness test of a file's owner; and the
// running executable's folder.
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
// True when `path` (a regular file, not followed if a symlink) can be locked
// exclusively with flock(2) now, that is, when no live process holds a lock on it: the
// sign wla3 and Fast DDS use for a shared-memory file's owner being dead, since the
// kernel drops a process's locks when it dies, however it dies. False when it cannot be
// opened or someone holds a lock. Never blocks; the lock taken to test is released.
bool NobodyHoldsLock(const std::string& path);
// The folder of the running executable (/proc/self/exe), which installed and build-tree
// programs find their siblings and data from; empty when it cannot be read.
std::string ExecutableDir();

}  // namespace wla3
