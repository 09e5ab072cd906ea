// Fuzz target: the job-spec parser and its schema check (what `wla3 submit` and the
// coordinator run on text from any client). Any input must give a JobSpec or an error
// Status; a crash, a hang or a sanitizer report is a bug.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "wla3/jobs/job_spec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto spec = wla3::jobs::ParseJobSpec(text, "fuzz.yaml");
  // An error must name what was wrong: never an empty message.
  if (!spec.ok() && spec.status().ToString().empty()) __builtin_trap();
  return 0;
}
