// The names the simulated G1 tabletop knows (catalogue/tasks.h), as lists the stages'
// options are checked against, and the comma-list parsing those options share.
#pragma once

#include <sstream>
#include <string>
#include <vector>

#include "wla3/catalogue/tasks.h"

namespace wla3::stages {

inline const std::vector<std::string> kAllTasks(catalogue::kTaskNames,
                                                catalogue::kTaskNames + catalogue::kNumTasks);
inline const std::vector<std::string> kAllSettings(catalogue::kSettingNames,
                                                   catalogue::kSettingNames +
                                                       catalogue::kNumSettings);
inline const std::vector<std::string> kAllFamilies(catalogue::kFamilyNames,
                                                   catalogue::kFamilyNames +
                                                       catalogue::kNumFamilies);

// The items of a comma list; "" or "all" means every item of `all`.
inline std::vector<std::string> SplitList(const std::string& s,
                                          const std::vector<std::string>& all) {
  if (s.empty() || s == "all") return all;
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

}  // namespace wla3::stages
