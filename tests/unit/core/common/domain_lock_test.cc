#include "wla3/common/domain_lock.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "wla3/common/file.h"
#include "wla3/testing/support.h"

namespace wla3 {
namespace {

namespace fs = std::filesystem;

TEST(DomainLock, ClaimsAreDistinctInRangeAndInAPrivateFolder) {
  auto dir = DomainLockDir();
  ASSERT_TRUE(dir.ok()) << dir.status().ToString();
  struct stat st {};
  ASSERT_EQ(::lstat(dir->c_str(), &st), 0);
  EXPECT_TRUE(S_ISDIR(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0700u);
  EXPECT_EQ(st.st_uid, ::geteuid());

  auto a = DomainLock::TakeFree(7);
  auto b = DomainLock::TakeFree(7);  // the same start: the next free one
  ASSERT_TRUE(a.ok() && b.ok()) << a.status().ToString() << b.status().ToString();
  EXPECT_NE(a->domain(), b->domain());
  for (int d : {a->domain(), b->domain()}) {
    EXPECT_GE(d, kPrivateDomainFirst);
    EXPECT_LT(d, kPrivateDomainFirst + kPrivateDomainCount);
  }
  const std::string path = *dir + "/" + std::to_string(a->domain()) + ".lock";
  EXPECT_FALSE(NobodyHoldsLock(path)) << "a live claim holds its lock";
  { DomainLock gone = std::move(a).value(); }
  EXPECT_TRUE(NobodyHoldsLock(path)) << "a destroyed claim releases its lock";
}

class PrivateDir : public ::testing::Test {
 protected:
  testing::TempDir tmp_{"wla3-private-dir"};
  std::string At(const std::string& name) const { return tmp_.File(name); }
};

TEST_F(PrivateDir, IsCreatedWithMode0700AndAcceptedAgain) {
  ASSERT_TRUE(MakePrivateDir(At("p")).ok());
  struct stat st {};
  ASSERT_EQ(::lstat(At("p").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0700u);
  EXPECT_TRUE(MakePrivateDir(At("p")).ok()) << "an existing private folder is fine";
}

TEST_F(PrivateDir, ALinkIsRefusedAndNotFollowed) {
  fs::create_directory(At("target"));
  fs::permissions(At("target"), fs::perms::owner_all);
  fs::create_directory_symlink(At("target"), At("link"));
  const Status s = MakePrivateDir(At("link"));
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find(At("link")), std::string::npos) << s.ToString();
  EXPECT_NE(s.message().find("symbolic link"), std::string::npos) << s.ToString();
}

TEST_F(PrivateDir, AFolderOthersMayChangeIsRefusedWithItsMode) {
  fs::create_directory(At("open"));
  ASSERT_EQ(::chmod(At("open").c_str(), 0777), 0);
  const Status s = MakePrivateDir(At("open"));
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("mode 0777"), std::string::npos) << s.ToString();
}

TEST_F(PrivateDir, AnotherUsersFolderIsRefused) {
  if (::geteuid() != 0) GTEST_SKIP() << "giving a folder to another user needs root";
  ASSERT_TRUE(MakePrivateDir(At("theirs")).ok());
  ASSERT_EQ(::chown(At("theirs").c_str(), 65534, 65534), 0);  // nobody
  const Status s = MakePrivateDir(At("theirs"));
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("belongs to uid 65534"), std::string::npos) << s.ToString();
}

TEST_F(PrivateDir, AFileIsRefused) {
  std::ofstream(At("file")) << "x";
  const Status s = MakePrivateDir(At("file"));
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("not a folder"), std::string::npos) << s.ToString();
}

}  // namespace
}  // namespace wla3
