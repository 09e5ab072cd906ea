#include "stable_mapping.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstring>
#include <string>

namespace wla3::collective {
namespace {

// A /dev/shm file of `bytes` filled with `fill`, mapped read-write, as Fast DDS maps a
// data-sharing writer's pool into a reader; unlinked and unmapped by the destructor
// unless Unmap() ran first.
struct ShmFile {
  ShmFile(const std::string& tag, size_t bytes, char fill) : bytes(bytes) {
    path = "/dev/shm/wla3-stable-mapping-" + tag + "-" + std::to_string(getpid());
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_TRUNC, 0600);
    EXPECT_GE(fd, 0);
    EXPECT_EQ(::ftruncate(fd, static_cast<off_t>(bytes)), 0);
    base = static_cast<char*>(::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0));
    ::close(fd);
    EXPECT_NE(base, MAP_FAILED);
    std::memset(base, fill, bytes);
  }
  void Unmap() {
    ::munmap(base, bytes);
    base = nullptr;
  }
  ~ShmFile() {
    if (base != nullptr) ::munmap(base, bytes);
    ::unlink(path.c_str());
  }
  std::string path;
  size_t bytes;
  char* base = nullptr;
};

TEST(StableMapping, ShowsTheSameBytesAfterTheOriginalMappingAndTheFileAreGone) {
  ShmFile pool("gone", 1 << 16, 'a');
  char* chunk = pool.base + 4096;
  std::memcpy(chunk, "held chunk", 10);
  StableMapping m;
  auto own = m.Translate(chunk, 10);
  ASSERT_TRUE(own.ok()) << own.status().ToString();
  EXPECT_NE(*own, static_cast<const void*>(chunk));
  EXPECT_EQ(m.file(), pool.path);
  // The same pages: a write through the original shows through the own mapping.
  chunk[0] = 'H';
  EXPECT_EQ(std::memcmp(*own, "Held chunk", 10), 0);
  pool.Unmap();
  ::unlink(pool.path.c_str());
  EXPECT_EQ(std::memcmp(*own, "Held chunk", 10), 0);
}

TEST(StableMapping, MapsAgainWhenAPointerLiesInAnotherFile) {
  ShmFile first("first", 1 << 14, '1');
  ShmFile second("second", 1 << 14, '2');
  StableMapping m;
  auto a = m.Translate(first.base + 100, 8);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_EQ(*static_cast<const char*>(*a), '1');
  auto b = m.Translate(second.base + 100, 8);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_EQ(*static_cast<const char*>(*b), '2');
  EXPECT_EQ(m.file(), second.path);
}

TEST(StableMapping, RefusesMemoryThatIsNotASharedMemoryFile) {
  std::string heap(64, 'x');
  StableMapping m;
  auto own = m.Translate(heap.data(), heap.size());
  EXPECT_EQ(own.status().code(), Code::kNotFound) << own.status().ToString();
  ShmFile pool("short", 4096, 'p');
  // A range that runs past the end of the mapping that holds its start.
  EXPECT_EQ(m.Translate(pool.base + 4000, 200).status().code(), Code::kNotFound);
}

}  // namespace
}  // namespace wla3::collective
