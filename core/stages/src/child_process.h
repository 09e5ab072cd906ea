// The programs a stage drives (wla3-policy, wla3-g1sim) run as wla3::Child processes
// (wla3/common/child_process.h); this header adds where those programs are.
#pragma once

#include <string>

#include "wla3/common/child_process.h"

namespace wla3::stages {

using wla3::Child;

// The folder of the wla3 programs a stage starts: the worker's environment's
// WLA3_BIN_DIR, else the folder of the running executable. Never a job option: a spec
// does not choose the programs a worker runs.
std::string BinDir();

}  // namespace wla3::stages
