#include "wla3/common/domain_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <utility>

namespace wla3 {

Status MakePrivateDir(const std::string& path) {
  if (::mkdir(path.c_str(), 0700) != 0 && errno != EEXIST)
    return Status::Unavailable("cannot create " + path + ": " + std::strerror(errno));
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0)
    return Status::Unavailable("cannot stat " + path + ": " + std::strerror(errno));
  if (S_ISLNK(st.st_mode))
    return Status::FailedPrecondition(path +
                                      " is a symbolic link, not a private folder; "
                                      "remove it");
  if (!S_ISDIR(st.st_mode)) return Status::FailedPrecondition(path + " is not a folder; remove it");
  if (st.st_uid != ::geteuid())
    return Status::FailedPrecondition(path + " belongs to uid " + std::to_string(st.st_uid) +
                                      ", not to this user (uid " + std::to_string(::geteuid()) +
                                      ")");
  if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", unsigned(st.st_mode & 07777));
    return Status::FailedPrecondition(path + " has mode " + mode +
                                      ": others may change it; chmod 0700 " + path);
  }
  return Status::Ok();
}

Expected<std::string> DomainLockDir() {
  const std::string user_dir = "/tmp/wla3-" + std::to_string(::geteuid());
  WLA3_RETURN_IF_ERROR(MakePrivateDir(user_dir));
  const std::string dir = user_dir + "/domains";
  WLA3_RETURN_IF_ERROR(MakePrivateDir(dir));
  return dir;
}

Expected<DomainLock> DomainLock::TakeFree(uint64_t salt) {
  WLA3_ASSIGN_OR_RETURN(const std::string dir, DomainLockDir());
  const int start = static_cast<int>(salt % kPrivateDomainCount);
  for (int i = 0; i < kPrivateDomainCount; ++i) {
    const int domain = kPrivateDomainFirst + (start + i) % kPrivateDomainCount;
    const std::string path = dir + "/" + std::to_string(domain) + ".lock";
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0600);
    if (fd < 0) continue;
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) return DomainLock(fd, domain);
    ::close(fd);
  }
  return Status::Unavailable("no free DDS domain in " + std::to_string(kPrivateDomainFirst) + ".." +
                             std::to_string(kPrivateDomainFirst + kPrivateDomainCount - 1) +
                             " on this host: every lock in " + dir + " is held");
}

DomainLock::DomainLock(DomainLock&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), domain_(std::exchange(other.domain_, -1)) {}

DomainLock& DomainLock::operator=(DomainLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    domain_ = std::exchange(other.domain_, -1);
  }
  return *this;
}

DomainLock::~DomainLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace wla3
