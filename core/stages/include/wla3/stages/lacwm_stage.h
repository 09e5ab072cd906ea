// The `lacwm` stage: LAC-WM pre-training on episodes with their WLAM annotations
// (paper §3.2 "Dynamics", Appendix B; docs/gpm.md). Data-parallel over TrainingLoop
// with two branches (velocity, temporal difference; no EMA normalisation: the paper's
// objective is their lambda-weighted sum). Writes lacwm.ckpt (model_config
// LacwmOptions::ConfigString(), so a later stage knows the architecture and the
// instruction vocabulary) and, on rank 0, lacwm_eval.json: the future-feature error on
// held-out episodes with latent and language conditions, latent only, language only
// and observation only.
#pragma once

#include <memory>

#include "wla3/stages/stage.h"

namespace wla3::stages {

std::unique_ptr<Stage> MakeLacwmStage();

}  // namespace wla3::stages
