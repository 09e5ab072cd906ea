// Read-only access to one job's artifact folder (<artifact_dir>/<job>/), behind the
// `files` and `fetch` control ops (jobs/artifact_transfer.h) and the HTTP API's file
// routes. Paths are relative to that folder, '/'-separated.
//
// Only regular files inside the folder are listed or read. A path that is absolute, has
// an empty, "." or ".." component, or resolves (through a symbolic link) outside the
// folder is refused, so a client reads what the job wrote and nothing else. Hidden names
// (".x") are files still being written (video.h) and are neither listed nor read.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::coordinator {

struct ArtifactFile {
  std::string path;  // relative to the job's folder
  int64_t size = 0;
  int64_t mtime_ms = 0;
};

struct ArtifactListing {
  std::vector<ArtifactFile> files;  // sorted by path
  bool truncated = false;           // more than `limit` matched
};

// The regular files under `under` (a relative folder or file; empty: the whole folder),
// at most `limit`. Errors: InvalidArgument (a path refused as above), NotFound (the job's
// folder or `under` does not exist).
Expected<ArtifactListing> ListArtifactFiles(const std::string& job_dir, const std::string& under,
                                            size_t limit);

// The absolute path of the regular file `relative` in `job_dir`. Errors: InvalidArgument
// (refused as above), NotFound (no such file, or not a regular file).
Expected<std::string> ResolveArtifactFile(const std::string& job_dir, const std::string& relative);

struct ArtifactChunk {
  int64_t size = 0;    // the whole file's
  int64_t offset = 0;  // of `bytes`
  std::string bytes;   // at most the requested length; empty at or past the end
};
// Up to `length` bytes of `relative` from `offset`. Errors: as ResolveArtifactFile,
// InvalidArgument (offset < 0 or length < 1), IoError.
Expected<ArtifactChunk> ReadArtifactChunk(const std::string& job_dir, const std::string& relative,
                                          int64_t offset, int64_t length);

}  // namespace wla3::coordinator
