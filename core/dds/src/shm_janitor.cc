#include "wla3/dds/shm_janitor.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <ctime>
#include <filesystem>
#include <mutex>
#include <vector>

#include "wla3/common/file.h"
#include "wla3/common/log.h"

namespace wla3::dds {
namespace {

// The segment that the lock file `name` ("fastrtps_<16 hex>_el") guards, or "".
std::string SegmentOfLock(const std::string& name) {
  const std::string prefix = "fastrtps_", suffix = "_el";
  if (name.size() != prefix.size() + 16 + suffix.size() || name.rfind(prefix, 0) != 0 ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
    return "";
  for (size_t i = prefix.size(); i < prefix.size() + 16; ++i)
    if (!std::isxdigit(static_cast<unsigned char>(name[i]))) return "";
  return name.substr(0, name.size() - suffix.size());
}

uint64_t AllocatedBytes(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? uint64_t(st.st_blocks) * 512u : 0u;
}

}  // namespace

ShmCleanup RemoveDeadFastDdsFiles(const std::string& dir, std::chrono::seconds min_age) {
  ShmCleanup out;
  std::error_code ec;
  std::vector<std::string> locks;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (!SegmentOfLock(name).empty()) locks.push_back(name);
  }
  const std::time_t now = std::time(nullptr);
  for (const std::string& lock : locks) {
    const std::string lock_path = dir + "/" + lock, data_path = dir + "/" + SegmentOfLock(lock);
    struct stat st {};
    if (::lstat(lock_path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
    if (now - st.st_mtime < min_age.count()) continue;  // maybe still starting up
    if (!NobodyHoldsLock(lock_path)) continue;          // alive, or not ours to inspect
    out.bytes_freed += AllocatedBytes(data_path);
    ::unlink(data_path.c_str());
    ::unlink(lock_path.c_str());
    ++out.segments_removed;
  }
  return out;
}

void RemoveDeadFastDdsFilesOnce() {
  static std::once_flag once;
  std::call_once(once, [] {
    const ShmCleanup c = RemoveDeadFastDdsFiles();
    if (c.segments_removed > 0)
      WLA3_LOG(kDebug, "dds") << "removed " << c.segments_removed
                             << " dead Fast DDS segments from /dev/shm ("
                             << c.bytes_freed / (1024 * 1024) << " MiB freed)";
  });
}

}  // namespace wla3::dds
