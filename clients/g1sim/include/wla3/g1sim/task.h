// Tasks, evaluation settings and data families of the G1 simulator, and how each is
// named on command lines and in episode files.
//
// The six tasks follow the paper's AgiBot G1 benchmark: Eraser, Charger, Pencil Case
// and Stapler go onto the shelf, Book goes into the bookshelf, Trash into the bin.
// Settings: standard (the training distribution) and three shifted ones (spatial,
// illumination, background). Families: the robot itself (g1), a human hand with no
// recorded state (human, visual only) and a hand-held gripper whose pose is recorded
// (umi).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::g1sim {

enum class Task { kEraser, kCharger, kPencilCase, kStapler, kBook, kTrash };
enum class Setting { kStandard, kSpatial, kIllumination, kBackground };
enum class Family { kG1, kHuman, kUmi };
enum class Arm { kLeft = 0, kRight = 1 };

// Every value, in a stable order (used for "valid values" lists and result tables).
const std::vector<Task>& AllTasks();
const std::vector<Setting>& AllSettings();
const std::vector<Family>& AllFamilies();

// Stable lower-case names as used on command lines and in files: "eraser",
// "pencil_case", "standard", "g1", ...
std::string_view TaskName(Task t);
std::string_view SettingName(Setting s);
std::string_view FamilyName(Family f);
std::string_view ArmName(Arm a);

// Parse a name; an unknown name gives InvalidArgument listing the valid names.
// "pencil-case" and "PencilCase" are accepted for kPencilCase (case, '-' and '_' are
// ignored).
Expected<Task> ParseTask(std::string_view name);
Expected<Setting> ParseSetting(std::string_view name);
Expected<Family> ParseFamily(std::string_view name);
// Parses a comma-separated list; "all" gives every value.
Expected<std::vector<Task>> ParseTaskList(std::string_view names);
Expected<std::vector<Setting>> ParseSettingList(std::string_view names);

// The embodiment profile stored with an episode: "agibot_g1", "human_hand",
// "umi_gripper".
std::string_view EmbodimentProfile(Family f);

// English phrasings of the task's instruction (at least three per task).
const std::vector<std::string>& InstructionPhrasings(Task t);
// One phrasing picked deterministically from the seed.
std::string Instruction(Task t, uint64_t seed);

}  // namespace wla3::g1sim
