#include "wla3/dds/shm_janitor.h"

#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>
#include <utime.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "test_domain.h"
#include "wla3/dds/participant.h"
#include "wla3/testing/support.h"

namespace wla3::dds {
namespace {

namespace fs = std::filesystem;
using std::chrono::seconds;

class ShmJanitor : public ::testing::Test {
 protected:

  // A file of `bytes` bytes, `age_s` seconds old.
  std::string Make(const std::string& name, size_t bytes = 0, int age_s = 600) {
    const std::string path = dir_ + "/" + name;
    std::ofstream(path) << std::string(bytes, 'x');
    const time_t t = time(nullptr) - age_s;
    struct utimbuf times{t, t};
    EXPECT_EQ(utime(path.c_str(), &times), 0) << path;
    return path;
  }
  bool Exists(const std::string& name) const { return fs::exists(dir_ + "/" + name); }

  wla3::testing::TempDir tmp_{"wla3-shm-janitor"};
  const std::string dir_ = tmp_.path();
};

TEST_F(ShmJanitor, RemovesADeadSegmentAndKeepsAHeldOne) {
  Make("fastrtps_0123456789abcdef", 1 << 20);
  Make("fastrtps_0123456789abcdef_el");
  Make("fastrtps_fedcba9876543210", 1 << 20);
  const std::string held = Make("fastrtps_fedcba9876543210_el");
  // A lock held through another open file description, as a live owner holds it.
  const int fd = open(held.c_str(), O_RDWR);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(flock(fd, LOCK_EX | LOCK_NB), 0);
  ShmCleanup c = RemoveDeadFastDdsFiles(dir_, seconds(60));
  close(fd);
  EXPECT_EQ(c.segments_removed, 1);
  EXPECT_GE(c.bytes_freed, uint64_t{1} << 20);
  EXPECT_FALSE(Exists("fastrtps_0123456789abcdef"));
  EXPECT_FALSE(Exists("fastrtps_0123456789abcdef_el"));
  EXPECT_TRUE(Exists("fastrtps_fedcba9876543210"));
  EXPECT_TRUE(Exists("fastrtps_fedcba9876543210_el"));
}

TEST_F(ShmJanitor, AYoungUnlockedSegmentMayStillBeStartingAndIsKept) {
  Make("fastrtps_0123456789abcdef", 4096, 5);
  Make("fastrtps_0123456789abcdef_el", 0, 5);
  EXPECT_EQ(RemoveDeadFastDdsFiles(dir_, seconds(60)).segments_removed, 0);
  EXPECT_TRUE(Exists("fastrtps_0123456789abcdef"));
  EXPECT_EQ(RemoveDeadFastDdsFiles(dir_, seconds(1)).segments_removed, 1);
  EXPECT_FALSE(Exists("fastrtps_0123456789abcdef"));
}

// Ports are taken over in place by the next participant on that number, while live
// peers keep them mapped: a dead owner's port is never removed.
TEST_F(ShmJanitor, NeverRemovesAPortEvenOfADeadOwner) {
  Make("fastrtps_port7411", 4096);
  Make("fastrtps_port7411_el");
  Make("sem.fastrtps_port7411_mutex", 32);
  ShmCleanup c = RemoveDeadFastDdsFiles(dir_, seconds(0));
  EXPECT_EQ(c.segments_removed, 0);
  for (const char* name :
       {"fastrtps_port7411", "fastrtps_port7411_el", "sem.fastrtps_port7411_mutex"})
    EXPECT_TRUE(Exists(name)) << name;
}

TEST_F(ShmJanitor, LeavesFilesThatAreNotFastDdsSegmentsOrPorts) {
  for (const char* name : {"fastrtps_notahexname_el", "fastrtps_0123_el", "other_el",
                           "fastrtps_portabc_el", "wla3c.98.0", "fastrtps_0123456789abcdef"})
    Make(name, 16);
  ShmCleanup c = RemoveDeadFastDdsFiles(dir_, seconds(0));
  EXPECT_EQ(c.segments_removed, 0);
  for (const char* name : {"fastrtps_notahexname_el", "fastrtps_0123_el", "other_el",
                           "fastrtps_portabc_el", "wla3c.98.0", "fastrtps_0123456789abcdef"})
    EXPECT_TRUE(Exists(name)) << name;
}

// The kernel drops a process's flock when it dies, however it dies: a segment whose
// owner was killed with SIGKILL is removed, while its owner lived it was not.
TEST_F(ShmJanitor, TheLockOfAKilledOwnerIsReleasedAndItsSegmentRemoved) {
  Make("fastrtps_00000000deadbeef", 1 << 16);
  const std::string lock = Make("fastrtps_00000000deadbeef_el");
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // One process: the shell takes the lock on its fd 9, then becomes `sleep`, which
    // keeps fd 9 (and the lock) until it dies.
    execl("/bin/sh", "sh", "-c", "exec 9>>\"$0\"; flock -x 9; exec sleep 30", lock.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait (bounded) until the child holds the lock and has become `sleep`. Until then the
  // `flock` command, a process of its own, holds the lock too (the same open file), and
  // on a loaded host it can outlive the shell's kill by long enough for the pass below to
  // find the lock still held.
  auto is_sleep = [child] {
    std::ifstream comm("/proc/" + std::to_string(child) + "/comm");
    std::string name;
    return std::getline(comm, name) && name == "sleep";
  };
  bool held = false;
  for (int i = 0; i < 2000 && !held; ++i) {  // 20 s: a loaded host forks slowly
    const int fd = open(lock.c_str(), O_RDWR);
    held = flock(fd, LOCK_EX | LOCK_NB) != 0 && is_sleep();
    close(fd);
    if (!held) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(held) << "the child never took the lock and became sleep";
  EXPECT_EQ(RemoveDeadFastDdsFiles(dir_, seconds(0)).segments_removed, 0);
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  EXPECT_EQ(RemoveDeadFastDdsFiles(dir_, seconds(0)).segments_removed, 1);
  EXPECT_FALSE(Exists("fastrtps_00000000deadbeef"));
}

// What the janitor relies on, checked against Fast DDS itself: a live participant's
// segment lock in /dev/shm is held, so a pass never takes a live segment.
TEST(ShmJanitorOnFastDds, ALiveParticipantHoldsTheLockOfItsSegment) {
  auto locks = [] {
    std::set<std::string> out;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator("/dev/shm", ec)) {
      const std::string n = e.path().filename().string();
      if (n.size() == 9 + 16 + 3 && n.rfind("fastrtps_", 0) == 0 &&
          n.compare(n.size() - 3, 3, "_el") == 0)
        out.insert(e.path().string());
    }
    return out;
  };
  const std::set<std::string> before = locks();
  ParticipantOptions o;
  o.domain = testing::UniqueDomain();
  o.name = "shm-janitor-test";
  auto p = Participant::Create(o);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  int new_held = 0;
  for (const std::string& l : locks()) {
    if (before.count(l) != 0) continue;
    const int fd = open(l.c_str(), O_RDWR);
    if (fd < 0) continue;
    new_held += flock(fd, LOCK_EX | LOCK_NB) != 0 ? 1 : 0;
    close(fd);
  }
  EXPECT_GE(new_held, 1) << "no new held segment lock after creating a SHM participant";
}

}  // namespace
}  // namespace wla3::dds
