// `--set` overrides of a job spec, applied to its YAML before it is parsed, so that the
// result is checked exactly as a spec written that way (docs/cli.md):
//
//   KEY=VALUE          a top-level key: name, preset, seed, max_attempts, checkpoint_interval
//   STAGE.KEY=VALUE    a key of the stage STAGE (its name; its kind when it has none; or
//                      its index in the pipeline): world_size, max_attempts,
//                      checkpoint_interval, or else an option under `options`
//
// VALUE is read as YAML, so `steps=600`, `lockstep=true`, `world_size={min: 1, max: 2}`
// and `tasks=eraser,book` keep their types. Overrides apply in order; a later one wins.
//
//   Expected<std::string> y = ApplySpecOverrides(text, {"gpm_mid.steps=600", "seed=3"});
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::jobs {

// The spec's YAML with every override applied (comments are not kept). Errors:
// InvalidArgument naming the override: not KEY=VALUE or STAGE.KEY=VALUE, a VALUE that is
// not YAML, a stage the pipeline does not have (the error lists its stages), or a spec
// whose YAML has no pipeline list to apply a stage override to. Whether the key and value
// are allowed is ParseJobSpec's to say, on the returned text.
Expected<std::string> ApplySpecOverrides(std::string_view yaml,
                                         const std::vector<std::string>& overrides);

}  // namespace wla3::jobs
