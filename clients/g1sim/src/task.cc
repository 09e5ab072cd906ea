#include "wla3/g1sim/task.h"

#include <cctype>
#include <iterator>

#include "wla3/catalogue/embodiment.h"
#include "wla3/catalogue/tasks.h"

namespace wla3::g1sim {
namespace {

std::string Normalize(std::string_view s) {
  std::string out;
  for (char c : s) {
    if (c == '-' || c == '_' || c == ' ') continue;
    out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  return out;
}

template <typename E, typename NameFn>
Expected<E> ParseEnum(std::string_view name, const std::vector<E>& all, NameFn fn,
                      const char* what) {
  const std::string want = Normalize(name);
  std::string valid;
  for (E e : all) {
    if (Normalize(fn(e)) == want) return e;
    if (!valid.empty()) valid += ", ";
    valid += std::string(fn(e));
  }
  return Status::InvalidArgument("unknown " + std::string(what) + " '" + std::string(name) +
                                 "'; valid " + what + "s: " + valid);
}

template <typename E, typename ParseFn>
Expected<std::vector<E>> ParseList(std::string_view names, const std::vector<E>& all,
                                   ParseFn parse) {
  if (Normalize(names) == "all") return all;
  std::vector<E> out;
  size_t start = 0;
  while (start <= names.size()) {
    size_t end = names.find(',', start);
    if (end == std::string_view::npos) end = names.size();
    std::string_view item = names.substr(start, end - start);
    if (!item.empty()) {
      auto e = parse(item);
      if (!e.ok()) return e.status();
      out.push_back(*e);
    }
    start = end + 1;
  }
  if (out.empty()) return Status::InvalidArgument("empty list '" + std::string(names) + "'");
  return out;
}

}  // namespace

const std::vector<Task>& AllTasks() {
  static const std::vector<Task> v = {Task::kEraser,  Task::kCharger, Task::kPencilCase,
                                      Task::kStapler, Task::kBook,    Task::kTrash};
  return v;
}
const std::vector<Setting>& AllSettings() {
  static const std::vector<Setting> v = {Setting::kStandard, Setting::kSpatial,
                                         Setting::kIllumination, Setting::kBackground};
  return v;
}
const std::vector<Family>& AllFamilies() {
  static const std::vector<Family> v = {Family::kG1, Family::kHuman, Family::kUmi};
  return v;
}

// The enums count from 0 in the catalogue's orders.
static_assert(static_cast<int>(Task::kTrash) == catalogue::kNumTasks - 1);
static_assert(static_cast<int>(Setting::kBackground) == catalogue::kNumSettings - 1);
static_assert(static_cast<int>(Family::kUmi) == catalogue::kNumFamilies - 1);
static_assert(catalogue::kNumFamilies == catalogue::kNumEmbodiments);

std::string_view TaskName(Task t) { return catalogue::kTaskNames[static_cast<int>(t)]; }

std::string_view SettingName(Setting s) { return catalogue::kSettingNames[static_cast<int>(s)]; }

std::string_view FamilyName(Family f) { return catalogue::kFamilyNames[static_cast<int>(f)]; }
std::string_view ArmName(Arm a) { return a == Arm::kLeft ? "left" : "right"; }

Expected<Task> ParseTask(std::string_view name) {
  return ParseEnum(name, AllTasks(), TaskName, "task");
}
Expected<Setting> ParseSetting(std::string_view name) {
  return ParseEnum(name, AllSettings(), SettingName, "setting");
}
Expected<Family> ParseFamily(std::string_view name) {
  return ParseEnum(name, AllFamilies(), FamilyName, "family");
}
Expected<std::vector<Task>> ParseTaskList(std::string_view names) {
  return ParseList(names, AllTasks(), ParseTask);
}
Expected<std::vector<Setting>> ParseSettingList(std::string_view names) {
  return ParseList(names, AllSettings(), ParseSetting);
}

std::string_view EmbodimentProfile(Family f) {
  return catalogue::kEmbodimentNames[static_cast<int>(f)];
}

const std::vector<std::string>& InstructionPhrasings(Task t) {
  static const std::vector<std::vector<std::string>> kAll = [] {
    std::vector<std::vector<std::string>> all;
    for (const auto& phrasings : catalogue::kTaskPhrasings)
      all.emplace_back(std::begin(phrasings), std::end(phrasings));
    return all;
  }();
  return kAll[static_cast<int>(t)];
}

std::string Instruction(Task t, uint64_t seed) {
  const auto& p = InstructionPhrasings(t);
  return p[(seed * 2654435761u >> 7) % p.size()];
}

}  // namespace wla3::g1sim
