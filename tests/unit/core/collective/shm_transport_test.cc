// The shared-memory rings' lifetime: a live writer's ring is locked and kept, a killed
// writer's ring is removed by RemoveDeadShmRings (the streams themselves are tested
// across processes in tests/integration/collective).
#include "wla3/collective/transport/shm.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>
#include <utime.h>

#include <chrono>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "wla3/testing/support.h"

namespace wla3::collective {
namespace {

namespace fs = std::filesystem;
using std::chrono::seconds;

// A file `age_s` seconds old in `dir`.
std::string Make(const std::string& dir, const std::string& name, int age_s) {
  const std::string path = dir + "/" + name;
  std::ofstream(path) << std::string(4096, 'x');
  const time_t t = time(nullptr) - age_s;
  struct utimbuf times {t, t};
  EXPECT_EQ(utime(path.c_str(), &times), 0) << path;
  return path;
}

// A child process that holds an exclusive flock on `path` until it is killed, as a ring's
// writer does. Returns its pid once the lock is held.
pid_t HoldLockInAChild(const std::string& path) {
  int ready[2];
  EXPECT_EQ(pipe(ready), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = open(path.c_str(), O_RDWR);
    if (fd < 0 || flock(fd, LOCK_EX) != 0) _exit(1);
    (void)!write(ready[1], "x", 1);
    pause();
    _exit(0);
  }
  char c = 0;
  close(ready[1]);
  EXPECT_EQ(read(ready[0], &c, 1), 1) << "the child could not lock " << path;
  close(ready[0]);
  return pid;
}

TEST(RemoveDeadShmRings, RemovesAKilledWritersRingAndKeepsLiveYoungAndForeignFiles) {
  testing::TempDir dir("wla3-rings");
  const std::string killed = Make(dir.path(), "wla3c.5.ab.m0.all", 600);
  const std::string live = Make(dir.path(), "wla3c.5.ab.m1.all", 600);
  const std::string young = Make(dir.path(), "wla3c.5.ab.m2.all", 0);
  const std::string foreign = Make(dir.path(), "fastrtps_0123456789abcdef", 600);
  const pid_t killed_writer = HoldLockInAChild(killed);
  const pid_t live_writer = HoldLockInAChild(live);
  // While its writer lives, nothing is removed.
  EXPECT_EQ(RemoveDeadShmRings(dir.path(), seconds(10)).rings_removed, 0);
  kill(killed_writer, SIGKILL);
  waitpid(killed_writer, nullptr, 0);
  const ShmRingCleanup c = RemoveDeadShmRings(dir.path(), seconds(10));
  EXPECT_EQ(c.rings_removed, 1);
  EXPECT_GE(c.bytes_freed, 4096u);
  EXPECT_FALSE(fs::exists(killed));
  EXPECT_TRUE(fs::exists(live));
  EXPECT_TRUE(fs::exists(young));  // perhaps a writer between creating and locking it
  EXPECT_TRUE(fs::exists(foreign));
  kill(live_writer, SIGKILL);
  waitpid(live_writer, nullptr, 0);
}

TEST(RemoveDeadShmRings, ARealWritersRingIsLockedWhileItLivesAndGoneAfter) {
  ShmTransportOptions o;
  o.dds.domain = testing::UniqueDomain();
  o.dds.job = 0x5eed;
  o.dds.member = 0;
  o.depth = 2;
  o.chunk_floats = 16;
  const std::string ring =
      "/dev/shm/wla3c." + std::to_string(o.dds.domain) + ".5eed.m0.all";
  {
    auto t = CreateShmTransport(o);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    ASSERT_TRUE(fs::exists(ring));
    RemoveDeadShmRings("/dev/shm", seconds(0));
    EXPECT_TRUE(fs::exists(ring)) << "a live writer's ring was removed";
  }
  EXPECT_FALSE(fs::exists(ring));
}

}  // namespace
}  // namespace wla3::collective
