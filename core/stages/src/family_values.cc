#include "family_values.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "g1_catalogue.h"

namespace wla3::stages {

Expected<FamilyValues> ParseFamilyValues(const std::string& text, const std::string& option) {
  FamilyValues out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    const size_t eq = item.find('=');
    const std::string family = item.substr(0, eq);
    auto it = std::find(kAllFamilies.begin(), kAllFamilies.end(), family);
    if (eq == std::string::npos || it == kAllFamilies.end()) {
      return Status::InvalidArgument(option + ": '" + item +
                                     "' is not FAMILY=VALUE with FAMILY one of g1, human, umi");
    }
    std::optional<double>& slot = out[static_cast<size_t>(it - kAllFamilies.begin())];
    if (slot) return Status::InvalidArgument(option + ": " + family + " named twice");
    const std::string value = item.substr(eq + 1);
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    if (value.empty() || *end != '\0' || !std::isfinite(v) || v < 0) {
      return Status::InvalidArgument(option + ": the value of " + family + ", '" + value +
                                     "', is not a finite number >= 0");
    }
    slot = v;
  }
  return out;
}

}  // namespace wla3::stages
