// Stage options that give a number per embodiment family, written "g1=3,human=1,umi=1"
// (record's family_episodes, the policy stages' family_weights). Families are indexed in
// kAllFamilies order (g1, human, umi), which is also gpm::EmbodimentIndex's order.
#pragma once

#include <array>
#include <optional>
#include <string>

#include "wla3/common/status.h"

namespace wla3::stages {

using FamilyValues = std::array<std::optional<double>, 3>;  // unset: the family is not named

// Errors: InvalidArgument naming `option` and the entry (not FAMILY=VALUE, an unknown
// family, a value that is not a finite number >= 0, a family named twice).
Expected<FamilyValues> ParseFamilyValues(const std::string& text, const std::string& option);

}  // namespace wla3::stages
