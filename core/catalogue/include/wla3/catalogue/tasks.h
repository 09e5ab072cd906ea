// The simulated tabletop's tasks, settings and demonstrator families, written once: the
// simulator (clients/g1sim) builds its enums' names from them, and the stages, which
// start the simulator as a child process and never link MuJoCo, check their options
// against them.
//
//   catalogue::kTaskNames[2]          // "pencil_case"
//   catalogue::kTaskPhrasings[4][0]   // "move the book to the bookshelf"
//
// The orders are the simulator's enum orders (g1sim/task.h) and seed its scenes: append,
// never reorder. Pure data; thread-safe.
#pragma once

namespace wla3::catalogue {

inline constexpr int kNumTasks = 6;
inline constexpr const char* kTaskNames[kNumTasks] = {"eraser",  "charger", "pencil_case",
                                                      "stapler", "book",    "trash"};
// Four instructions per task; an episode's seed picks one (g1sim::Instruction).
inline constexpr int kPhrasingsPerTask = 4;
inline constexpr const char* kTaskPhrasings[kNumTasks][kPhrasingsPerTask] = {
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

inline constexpr int kNumSettings = 4;
inline constexpr const char* kSettingNames[kNumSettings] = {"standard", "spatial", "illumination",
                                                            "background"};

// Demonstrator families; family f records as embodiment profile kEmbodimentNames[f]
// (embodiment.h).
inline constexpr int kNumFamilies = 3;
inline constexpr const char* kFamilyNames[kNumFamilies] = {"g1", "human", "umi"};

}  // namespace wla3::catalogue
