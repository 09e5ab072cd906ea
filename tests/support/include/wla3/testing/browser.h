// Headless Chromium (Debian's `chromium`) for tests of what a user sees in a browser: a
// page's DOM after its scripts ran, and whether the browser plays a video.
#pragma once

#include <string>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::testing {

struct BrowserOptions {
  // Virtual time the page's scripts and fetches get before the DOM is taken.
  int virtual_time_ms = 6000;
  int width = 1400, height = 1000;
};

// The command-line flags of one headless run with its own profile in `profile_dir`.
std::vector<std::string> HeadlessChromiumFlags(const std::string& profile_dir,
                                               const BrowserOptions& options = {});

// The serialised DOM of `url` after its scripts ran (--dump-dom), bounded to 90 s.
// Errors: Unavailable (no chromium on PATH: apt-get install chromium), Internal (it
// exited non-zero), Timeout.
Expected<std::string> DumpDom(const std::string& url, const std::string& profile_dir,
                              const BrowserOptions& options = {});

// Loads the video file `path` in a page of its own (written to `scratch_dir`) and returns
// its duration in seconds as Chromium decoded it. Errors: those of DumpDom, and
// FailedPrecondition with the browser's MediaError code when it cannot play the file
// (e.g. 4, MEDIA_ERR_SRC_NOT_SUPPORTED, for MPEG-4 Part 2).
Expected<double> VideoDurationInChromium(const std::string& path, const std::string& scratch_dir);

}  // namespace wla3::testing
