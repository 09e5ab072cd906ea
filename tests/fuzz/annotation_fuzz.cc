// Fuzz target: the annotation reader (data::ReadAnnotation) on any bytes at an
// annotation's path. Each input is tried as it is and with its trailing checksum
// recomputed, so that mutations reach the header and size checks behind it. Any input
// must be read or refused with a Status; an exception, a crash or a sanitizer report is
// a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>

#include "fuzz_files.h"
#include "wla3/common/hash.h"
#include "wla3/data/annotation.h"

namespace {

void TryRead(const std::string& bytes) {
  const std::string& path = wla3::fuzz::WriteInput(
      "annotation", reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  auto a = wla3::data::ReadAnnotation(path);
  if (a.ok() && a->z_bar.size() != size_t(a->transitions) * size_t(a->latent_dim))
    __builtin_trap();  // accepted, but not what its header says
}

}  // namespace

// With WLA3_FUZZ_SEEDS set (tests/fuzz/run sets it), writes a valid annotation there.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* dir = wla3::fuzz::SeedDir();
  if (!dir) return 0;
  wla3::data::EpisodeAnnotation a;
  a.episode = "eraser_standard_g1_3.h5";
  a.transitions = 3;
  a.latent_dim = 4;
  a.feature_dim = 2;
  a.model_config = "wlam";
  a.z_bar.assign(12, 0.5f);
  a.g.assign(6, 1.0f);
  a.c_seg.assign(6, 2.0f);
  if (!wla3::data::WriteAnnotation(std::string(dir) + "/small.wlam", a).ok()) __builtin_trap();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  TryRead(bytes);
  if (bytes.size() >= 8) {
    const uint64_t h = wla3::Hash64(bytes.data(), bytes.size() - 8);
    std::memcpy(bytes.data() + bytes.size() - 8, &h, 8);
    TryRead(bytes);
  }
  return 0;
}
