#include "internal.h"

#include <sstream>

namespace wla3::collective::internal {

Status CheckChunk(const char* what, const ChunkHeader& got, const ChunkHeader& want) {
  if (got.generation == want.generation && got.op == want.op && got.kind == want.kind &&
      got.bucket == want.bucket && got.offset == want.offset && got.count == want.count &&
      got.step == want.step && got.bucket_floats == want.bucket_floats) {
    return Status::Ok();
  }
  std::ostringstream out;
  out << what << ": member " << got.src << " sent gen " << got.generation << " step " << got.step
      << " op " << got.op << " kind " << static_cast<uint32_t>(got.kind) << " bucket " << got.bucket
      << " offset " << got.offset << " count " << got.count << " of " << got.bucket_floats
      << ", expected gen " << want.generation << " step " << want.step << " op " << want.op
      << " kind " << static_cast<uint32_t>(want.kind) << " bucket " << want.bucket << " offset "
      << want.offset << " count " << want.count << " of " << want.bucket_floats;
  if (got.generation > want.generation) out << " (peer is in a newer generation)";
  return Status::FailedPrecondition(out.str());
}

}  // namespace wla3::collective::internal
