// A received Observation sample (idl/robot.idl) as the engine's Observation (policy.h):
// every field copied, nothing checked (CheckObservation does that). The service calls it
// on each sample its reader takes; the fuzz targets feed it decoded samples the same way.
#pragma once

#include "wla3/policy/policy.h"
#include "wla3_idl/robot.h"

namespace wla3::policy {

Observation FromSample(const wla3_msgs::msg::Observation& sample);

}  // namespace wla3::policy
