#include "wla3/testing/browser.h"

#include <filesystem>
#include <fstream>

#include "wla3/common/child_process.h"
#include "wla3/testing/support.h"

namespace wla3::testing {

std::vector<std::string> HeadlessChromiumFlags(const std::string& profile_dir,
                                               const BrowserOptions& o) {
  return {"--headless",
          "--no-sandbox",
          "--disable-gpu",
          "--disable-dev-shm-usage",
          "--no-first-run",
          "--mute-audio",
          "--allow-file-access-from-files",
          "--user-data-dir=" + profile_dir,
          "--window-size=" + std::to_string(o.width) + "," + std::to_string(o.height),
          "--virtual-time-budget=" + std::to_string(o.virtual_time_ms)};
}

Expected<std::string> DumpDom(const std::string& url, const std::string& profile_dir,
                              const BrowserOptions& options) {
  const std::string chromium = FindOnPath("chromium");
  if (chromium.empty())
    return Status::Unavailable("headless Chromium is needed: apt-get install chromium");
  std::vector<std::string> args = HeadlessChromiumFlags(profile_dir, options);
  args.push_back("--dump-dom");
  args.push_back(url);
  WLA3_ASSIGN_OR_RETURN(RunResult r,
                        RunProcess(Command(chromium, args), Deadline::InMillis(90000)));
  if (r.exit_code != 0)
    return Status::Internal("chromium exited with " + std::to_string(r.exit_code) + ": " +
                            r.output);
  return r.output;
}

Expected<double> VideoDurationInChromium(const std::string& path, const std::string& scratch_dir) {
  namespace fs = std::filesystem;
  fs::create_directories(scratch_dir);
  const std::string page = scratch_dir + "/video.html";
  // loadeddata: the first frame was decoded, not only the container's header read.
  std::ofstream(page)
      << "<!doctype html><html><body><video id=\"v\" muted preload=\"auto\" src=\"file://"
      << fs::absolute(path).string()
      << "\"></video><p id=\"out\">pending</p><script>"
         "const v = document.getElementById('v'), o = document.getElementById('out');"
         "v.addEventListener('loadeddata', () => { o.textContent = 'duration=' + v.duration; });"
         "v.addEventListener('error', () => { o.textContent = 'error=' + (v.error ? "
         "v.error.code : 0); });</script></body></html>";
  WLA3_ASSIGN_OR_RETURN(std::string dom, DumpDom("file://" + fs::absolute(page).string(),
                                                 scratch_dir + "/profile", {4000, 800, 600}));
  const size_t at = dom.find("<p id=\"out\">");
  if (at == std::string::npos) return Status::Internal("the page's DOM has no result: " + dom);
  const std::string text = dom.substr(at + 12, dom.find('<', at + 12) - at - 12);
  if (text.rfind("duration=", 0) == 0) return std::stod(text.substr(9));
  return Status::FailedPrecondition("Chromium did not play " + path + ": " + text);
}

}  // namespace wla3::testing
