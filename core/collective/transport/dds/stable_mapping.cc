#include "stable_mapping.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace wla3::collective {

StableMapping::~StableMapping() { Unmap(); }

void StableMapping::Unmap() {
  if (own_ != nullptr) ::munmap(own_, own_bytes_);
  own_ = nullptr;
  own_bytes_ = 0;
  source_start_ = source_end_ = 0;
  file_.clear();
}

Expected<const void*> StableMapping::Translate(const void* p, size_t bytes) {
  const uintptr_t at = reinterpret_cast<uintptr_t>(p);
  if (own_ == nullptr || at < source_start_ || at + bytes > source_end_) {
    // Which mapping holds p, and of which file at which offset: /proc/self/maps lines
    // are "start-end perms offset dev inode path".
    std::ifstream maps("/proc/self/maps");
    std::string line;
    uintptr_t start = 0, end = 0;
    uint64_t offset = 0;
    std::string path;
    bool found = false;
    while (std::getline(maps, line)) {
      std::istringstream in(line);
      std::string range, perms, dev, inode;
      in >> range >> perms >> std::hex >> offset >> dev >> inode;
      std::getline(in >> std::ws, path);
      const size_t dash = range.find('-');
      if (dash == std::string::npos) continue;
      start = std::stoull(range.substr(0, dash), nullptr, 16);
      end = std::stoull(range.substr(dash + 1), nullptr, 16);
      if (at >= start && at + bytes <= end) {
        found = true;
        break;
      }
    }
    if (!found || path.rfind("/dev/shm/", 0) != 0)
      return Status::NotFound("the received chunk is not in a mapping of a /dev/shm file");
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0) return Status::IoError("opening " + path + ": " + std::strerror(errno));
    void* own = ::mmap(nullptr, end - start, PROT_READ, MAP_SHARED, fd, static_cast<off_t>(offset));
    const int mmap_errno = errno;
    ::close(fd);
    if (own == MAP_FAILED)
      return Status::IoError("mapping " + path + ": " + std::strerror(mmap_errno));
    Unmap();
    own_ = own;
    own_bytes_ = end - start;
    source_start_ = start;
    source_end_ = end;
    file_ = path;
  }
  return static_cast<const void*>(static_cast<const char*>(own_) + (at - source_start_));
}

}  // namespace wla3::collective
