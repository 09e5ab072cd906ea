// The `record` stage: scripted-expert episodes of the simulated G1 tabletop recorded to
// HDF5 (docs/data-format.md) as the first stage of a pipeline, so that a whole training
// job, data included, is one submission (DESIGN.md §6, §8; docs/job-spec.md "record").
//
// Work units are (family, task, setting) triples in that nesting order; unit i belongs to
// rank i % world. For each of its units a rank runs one `wla3-g1sim record` child
// (`episodes` episodes, or the family's count in `family_episodes`, e.g. "g1=20" for
// many robot demonstrations beside few human and UMI ones; seeds seed .. seed +
// episodes - 1, `image_size` px cameras; a unit with 0 episodes is skipped)
// writing into the stage's artifact folder, which later stages name as their `data`
// (`data: ../0-record`). A family named in `partial_episodes` ("g1=40") gets a second
// child per unit that records that many partial episodes, the first `partial_steps`
// steps of the demonstration, on the seeds after the whole ones (marked `partial` in
// the file; docs/data-format.md): cheap scenes for the reach, which the policy stages
// train on although they do not reach the goal. Every child has a wall-clock bound (episodes x
// episode_timeout_s), is killed and reaped on timeout, cancellation or error, and its
// output goes to rank-<r>/record-<unit>.log. Progress counts finished episodes.
//
// Resumption: a child that exited 0 leaves .recorded/<unit>.done (<unit>-partial.done
// for the partial run); a later attempt
// (after a worker died) skips those units and records the rest again (episode files are
// written atomically, so a killed child leaves none half-written under its final name).
//
// Result row per rank: `episodes` recorded, `partial_episodes` among them, `units`,
// `expert_failures` (whole episodes the scripted expert did not finish; they are kept:
// they are real, if imperfect, data),
// `seconds`. Errors: an unknown family, task or setting (InvalidArgument, naming it), a
// child that exits non-zero or overruns its bound (with the tail of its log),
// partial_steps over max_steps.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/stages/stage.h"

namespace wla3::stages {

struct RecordUnit {
  std::string family, task, setting;
  std::string Name() const { return family + "-" + task + "-" + setting; }
};

// The units of `rank` out of `world`, from comma lists (tasks/settings may be "all").
// Errors: InvalidArgument naming an unknown family, task or setting, or an empty list.
Expected<std::vector<RecordUnit>> RecordUnitsForRank(const std::string& families,
                                                     const std::string& tasks,
                                                     const std::string& settings, int rank,
                                                     int world);

std::unique_ptr<Stage> MakeRecordStage();

}  // namespace wla3::stages
