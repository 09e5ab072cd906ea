// The `gpm_mid` stage: generalist policy mid-training (paper §3.2, Appendix B;
// docs/gpm.md). VLM + SLA head + LARA expert over the data mixture (robot and UMI:
// both branches; human: latent branch only, zero state), with the frozen LAC-WM from
// the lacwm stage's checkpoint. Branches lat, rob, sem of TrainingLoop: masked sums
// with global counts, EMA normalisation from global values, weights lambda_lat,
// lambda_rob, lambda_sem. The `variant` option selects the cumulative ablation
// (baseline, lacwm, lara, full). Writes gpm_mid.ckpt (model_config led by "gpm_mid").
#pragma once

#include <memory>
#include <string>

#include "wla3/common/status.h"
#include "wla3/nn/parameter_arena.h"
#include "wla3/stages/stage.h"

namespace wla3::stages {

std::unique_ptr<Stage> MakeGpmMidStage();

// Loads a lacwm checkpoint's parameters into `arena` (which holds a GPM with a world
// model: names "lacwm.*" match). FailedPrecondition for a checkpoint of another kind.
Status LoadWorldModelInto(const std::string& lacwm_checkpoint, nn::ParameterArena* arena);

}  // namespace wla3::stages
