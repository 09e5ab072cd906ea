#pragma once
// Host-wide claims on private DDS domain numbers, so that the tests, the eval stage's
// ranks and local clusters (deploy/cluster.sh, deploy/private_domain.sh) of one user
// never share a domain: a claim is an flock on DomainLockDir()/<domain>.lock, which the
// kernel drops when its holder dies, however it dies.
//
//   auto claim = DomainLock::TakeFree(getpid());   // some free domain of the range
//   if (!claim.ok()) return claim.status();
//   RunOn(claim->domain());                        // held until `claim` is destroyed
//
// The folder is private to the user (mode 0700, owned by them, not a link): a shared,
// world-writable folder would let another user's process squat on or redirect the lock
// files. Two users on one host therefore claim domains independently; they keep apart
// by choosing --domain, or by the secure profile (docs/security.md).

#include <cstdint>
#include <string>

#include "wla3/common/status.h"

namespace wla3 {

// The private domains handed out: kPrivateDomainFirst .. + kPrivateDomainCount - 1.
inline constexpr int kPrivateDomainFirst = 100;
inline constexpr int kPrivateDomainCount = 130;

// /tmp/wla3-<euid>/domains, made (with its parent) on first use with mode 0700. An error
// names the path when it exists but is not this user's private folder: a link, not a
// folder, another owner, or readable or writable by group or others.
Expected<std::string> DomainLockDir();

// Makes `path` a folder private to this user: creates it with mode 0700 if missing,
// never follows a link at `path`, and refuses what MakePrivateDir's caller could not
// trust (see DomainLockDir). The parent must exist.
Status MakePrivateDir(const std::string& path);

class DomainLock {
 public:
  // The first free domain of the range, starting from a place chosen by `salt` (a pid, a
  // job's hash) so that concurrent claimers rarely try the same one.
  static Expected<DomainLock> TakeFree(uint64_t salt);

  DomainLock(DomainLock&& other) noexcept;
  DomainLock& operator=(DomainLock&& other) noexcept;
  DomainLock(const DomainLock&) = delete;
  DomainLock& operator=(const DomainLock&) = delete;
  ~DomainLock();

  int domain() const { return domain_; }

 private:
  DomainLock(int fd, int domain) : fd_(fd), domain_(domain) {}
  int fd_ = -1;
  int domain_ = -1;
};

}  // namespace wla3
