// Fuzz target: the checkpoint loader (LoadCheckpoint, InspectCheckpoint), on bytes a
// damaged disk or another program could leave at a checkpoint's path. Each input is
// tried twice: as it is, and with every section's checksum recomputed, so that the
// fuzzer reaches the parsing behind the checksums (the table, the shapes, the state)
// instead of stopping at the first checksum. Any input must be loaded or refused with a
// Status, leaving the arena as it was when refused.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "fuzz_files.h"
#include "wla3/common/hash.h"
#include "wla3/nn/checkpoint.h"

namespace {

// The layout of checkpoint.h: 16 header bytes, then sections of u32 tag, u64 length,
// payload, u64 Hash64(payload). Walks as far as the lengths allow.
void FixChecksums(std::vector<uint8_t>& b) {
  size_t at = 16;
  while (at + 12 <= b.size()) {
    uint64_t len = 0;
    std::memcpy(&len, b.data() + at + 4, sizeof len);
    if (len > b.size() - at - 12 || b.size() - at - 12 - len < 8) return;
    const uint64_t h = wla3::Hash64(b.data() + at + 12, len);
    std::memcpy(b.data() + at + 12 + len, &h, sizeof h);
    at += 12 + len + 8;
  }
}

// The model every input is loaded into: two parameters, sealed as a model's are.
void MakeArena(wla3::nn::ParameterArena& arena) {
  arena.Add("a", {3, 4}, wla3::nn::Init::Uniform(-1, 1));
  arena.Add("b", {5}, wla3::nn::Init::Uniform(-1, 1));
  (void)arena.View(0);
}

void TryLoad(const std::string& path, bool with_targets) {
  (void)wla3::nn::InspectCheckpoint(path);
  wla3::nn::ParameterArena arena(1);
  MakeArena(arena);
  const std::vector<float> before(arena.data(), arena.data() + arena.size());
  wla3::nn::TrainingState state;
  wla3::nn::AdamW adam(arena, {});
  wla3::nn::ParamEma ema(arena, 0.9f);
  wla3::nn::LoadTargets targets;
  if (with_targets) targets = {&adam, &ema};
  wla3::Status s = wla3::nn::LoadCheckpoint(path, "fuzz", arena, &state, targets);
  if (!s.ok() && std::memcmp(before.data(), arena.data(), before.size() * sizeof(float)) != 0)
    __builtin_trap();  // a refused checkpoint changed the arena
}

}  // namespace

// With WLA3_FUZZ_SEEDS set (tests/fuzz/run sets it), writes valid checkpoints of the
// fuzzed model there, with and without optimiser moments and EMA: the seeds the
// mutations start from.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* dir = wla3::fuzz::SeedDir();
  if (!dir) return 0;
  wla3::nn::ParameterArena arena(1);
  MakeArena(arena);
  wla3::nn::TrainingState state;
  state.step = 7;
  state.rng_state = {1, 2, 3};
  state.data_cursor = "cursor";
  wla3::nn::AdamW adam(arena, {});
  wla3::nn::ParamEma ema(arena, 0.9f);
  const std::string d(dir);
  if (!wla3::nn::SaveCheckpoint(d + "/plain.ckpt", "fuzz", arena, state).ok() ||
      !wla3::nn::SaveCheckpoint(d + "/full.ckpt", "fuzz", arena, state, {&adam, &ema}).ok())
    __builtin_trap();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  TryLoad(wla3::fuzz::WriteInput("checkpoint", data, size), false);
  std::vector<uint8_t> bytes(data, data + size);
  FixChecksums(bytes);
  const std::string& fixed = wla3::fuzz::WriteInput("checkpoint", bytes.data(), bytes.size());
  TryLoad(fixed, false);
  TryLoad(fixed, true);
  return 0;
}
