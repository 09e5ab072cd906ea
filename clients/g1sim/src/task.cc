#include "wla3/g1sim/task.h"

#include <cctype>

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

std::string_view TaskName(Task t) {
  switch (t) {
    case Task::kEraser:
      return "eraser";
    case Task::kCharger:
      return "charger";
    case Task::kPencilCase:
      return "pencil_case";
    case Task::kStapler:
      return "stapler";
    case Task::kBook:
      return "book";
    case Task::kTrash:
      return "trash";
  }
  return "?";
}
std::string_view SettingName(Setting s) {
  switch (s) {
    case Setting::kStandard:
      return "standard";
    case Setting::kSpatial:
      return "spatial";
    case Setting::kIllumination:
      return "illumination";
    case Setting::kBackground:
      return "background";
  }
  return "?";
}
std::string_view FamilyName(Family f) {
  switch (f) {
    case Family::kG1:
      return "g1";
    case Family::kHuman:
      return "human";
    case Family::kUmi:
      return "umi";
  }
  return "?";
}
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
  switch (f) {
    case Family::kG1:
      return "agibot_g1";
    case Family::kHuman:
      return "human_hand";
    case Family::kUmi:
      return "umi_gripper";
  }
  return "?";
}

const std::vector<std::string>& InstructionPhrasings(Task t) {
  static const std::vector<std::vector<std::string>> kAll = {
      {"place the eraser on the shelf", "put the eraser onto the shelf",
       "pick up the eraser and set it on the shelf", "move the eraser to the shelf"},
      {"place the charger on the shelf", "put the charger onto the shelf",
       "pick up the phone charger and put it on the shelf", "move the charger to the shelf"},
      {"place the pencil case on the shelf", "put the pencil case onto the shelf",
       "pick up the pencil case and set it on the shelf", "move the pencil case to the shelf"},
      {"place the stapler on the shelf", "put the stapler onto the shelf",
       "pick up the stapler and set it on the shelf", "move the stapler to the shelf"},
      {"move the book to the bookshelf", "put the book into the bookshelf",
       "pick up the book and stand it in the bookshelf", "place the book on the bookshelf"},
      {"discard the trash in the bin", "throw the trash into the bin",
       "pick up the paper ball and drop it in the bin", "put the rubbish in the trash bin"},
  };
  return kAll[static_cast<int>(t)];
}

std::string Instruction(Task t, uint64_t seed) {
  const auto& p = InstructionPhrasings(t);
  return p[(seed * 2654435761u >> 7) % p.size()];
}

}  // namespace wla3::g1sim
