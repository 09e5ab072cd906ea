// Checkpoints: a versioned, checksummed file holding a model's parameters, optimiser
// moments, EMA, step, RNG state and data cursor, so that training resumes mid-epoch
// exactly (DESIGN.md §5).
//
// Format (little-endian; docs/compute-core.md has the byte layout):
//   "WLA3CKPT" magic, u32 format version, u32 section count, then sections, each
//   u32 tag, u64 payload length, payload, u64 Hash64(payload). Sections: HEAD (model
//   config string, parameter table: names, shapes, offsets, arena size), PARM, ADAM
//   (optional), EMA_ (optional), STAT (step, RNG state, data cursor, counters), and
//   END_ (empty), which must come last: a file cut short anywhere is detected.
//
// Loading validates the whole file (magic, version, every checksum, table against the
// arena, config string) before it changes anything: a truncated, corrupt or mismatched
// checkpoint is refused with a Status that says which and why, and the arena,
// optimiser and state are left as they were. Writing goes to "<path>.tmp.<pid>", is
// flushed, then renamed over `path`, so a crash never leaves a partial checkpoint.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/nn/optimizer.h"
#include "wla3/nn/parameter_arena.h"

namespace wla3::nn {

inline constexpr uint32_t kCheckpointVersion = 1;

// What a training loop needs besides the tensors to resume exactly.
struct TrainingState {
  int64_t step = 0;                 // global step (the sampler's position follows from it)
  std::vector<uint64_t> rng_state;  // e.g. tensor::Rng::State, or several of them
  std::string data_cursor;          // opaque bytes from the data layer (epoch, offsets)
};

struct CheckpointParts {
  const AdamW* optimizer = nullptr;  // null: no ADAM section
  const ParamEma* ema = nullptr;     // null: no EMA_ section
};

// Writes atomically. model_config identifies the architecture (e.g. the serialised
// model Options); loading requires the same string.
Status SaveCheckpoint(const std::string& path, const std::string& model_config,
                      const ParameterArena& arena, const TrainingState& state,
                      const CheckpointParts& parts = {});

struct LoadTargets {
  AdamW* optimizer = nullptr;  // non-null: the file must have an ADAM section
  ParamEma* ema = nullptr;     // non-null: the file must have an EMA_ section
};

// Loads into arena (and the targets) only if every check passes.
Status LoadCheckpoint(const std::string& path, const std::string& model_config,
                      ParameterArena& arena, TrainingState* state, const LoadTargets& targets = {});

// Header facts without loading tensors (validates every checksum).
struct CheckpointInfo {
  uint32_t version = 0;
  std::string model_config;
  std::vector<ParamInfo> params;
  uint64_t arena_size = 0;
  bool has_optimizer = false;
  bool has_ema = false;
  TrainingState state;
};
Expected<CheckpointInfo> InspectCheckpoint(const std::string& path);

}  // namespace wla3::nn
