// The `gpm_post` stage: generalist policy post-training (paper §3.2; docs/gpm.md).
// Starts from a gpm_mid checkpoint (same variant and widths), drops the semantic query,
// the SLA head and L_sem, and trains the latent and robot branches on task demos (human
// demos latent-only, robot loss masked). Writes gpm_post.ckpt, the checkpoint the
// policy service loads (models/gpm/inference.h), and on rank 0 eval.json: open-loop
// robot-action MSE on held-out demos against the mean-action baseline.
#pragma once

#include <memory>

#include "wla3/stages/stage.h"

namespace wla3::stages {

std::unique_ptr<Stage> MakeGpmPostStage();

}  // namespace wla3::stages
