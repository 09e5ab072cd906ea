// Helpers shared by the algorithm files (not part of the public interface).
#pragma once

#include <string>

#include "wla3/collective/communicator.h"

namespace wla3::collective::internal {

// OK when `got` is the chunk the caller expects next from that peer; otherwise
// FailedPrecondition describing both (the ranks' call sequences diverged, or the peer
// moved to a newer generation).
Status CheckChunk(const char* what, const ChunkHeader& got, const ChunkHeader& want);

}  // namespace wla3::collective::internal
