// Fuzz target: the episode reader (HDF5, core/data) on any bytes at an episode's path:
// a truncated copy, a damaged disk, a file from another program. ValidateEpisodeFile
// opens the file and reads every byte of every stream; ReadEpisode loads it as training
// does. Any input must be read or refused with a Status. HDF5 itself is Debian's,
// uninstrumented: the fuzzer steers by wla3's code, and a crash inside HDF5 is reported
// like any other.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "fuzz_files.h"
#include "wla3/data/episode.h"

namespace {

// A small G1 episode with every kind of stream: the seed the mutations start from.
wla3::data::Episode SeedEpisode() {
  namespace data = wla3::data;
  data::Episode ep;
  ep.attrs = {.embodiment = "agibot_g1",
              .family = "g1",
              .instruction = "pick up the eraser",
              .task = "eraser",
              .setting = "standard",
              .arm = "right",
              .success = true,
              .seed = 3};
  const size_t t = 3;
  ep.num_steps = static_cast<int>(t);
  auto floats = [&](size_t dim) {
    return data::Array<float>{{t, dim}, std::vector<float>(t * dim, 0.25f)};
  };
  ep.arrays[data::kStateJointPosition] = floats(14);
  ep.arrays[data::kStateEffectorPosition] = floats(2);
  ep.arrays[data::kActionJointPosition] = floats(14);
  ep.arrays[data::kActionEffectorPosition] = floats(2);
  ep.arrays[data::kTimestamp] = {{t}, {0.f, 1 / 30.f, 2 / 30.f}};
  ep.images["head"] = {{t, 4, 4, 3}, std::vector<uint8_t>(t * 48, 100)};
  ep.depth["head"] = {{t, 4, 4}, std::vector<uint16_t>(t * 16, 700)};
  ep.primitive = {{t}, {0, 1, 1}};
  ep.primitive_names = {"reach", "grasp"};
  return ep;
}

}  // namespace

// With WLA3_FUZZ_SEEDS set (tests/fuzz/run sets it), writes the seed episode there.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* dir = wla3::fuzz::SeedDir();
  if (dir && !wla3::data::WriteEpisode(std::string(dir) + "/g1.h5", SeedEpisode()).ok())
    __builtin_trap();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string& path = wla3::fuzz::WriteInput("episode", data, size);
  wla3::data::ValidationReport report = wla3::data::ValidateEpisodeFile(path);
  // A file the validator rejects must say why.
  if (!report.ok() && report.problems.front().empty()) __builtin_trap();
  (void)wla3::data::ReadEpisode(path);
  return 0;
}
