#include "wla3/coordinator/artifact_files.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "wla3/testing/support.h"

namespace wla3::coordinator {
namespace {

namespace fs = std::filesystem;

class ArtifactFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    job_ = dir_.File("art/job-1");
    fs::create_directories(job_ + "/6-eval/videos");
    fs::create_directories(job_ + "/5-gpm_post");
    std::ofstream(job_ + "/6-eval/report.md") << "| task |\n";
    std::ofstream(job_ + "/6-eval/videos/book_standard_1000.mp4") << std::string(1000, 'v');
    std::ofstream(job_ + "/6-eval/videos/.trash_standard_1000.mp4") << "half";
    std::ofstream(job_ + "/5-gpm_post/gpm_post.ckpt") << "weights";
    // Something outside the job's folder, and links to it from inside.
    std::ofstream(dir_.File("art/secret")) << "not the job's";
    fs::create_symlink(dir_.File("art/secret"), job_ + "/6-eval/leak");
    fs::create_directory_symlink(dir_.File("art"), job_ + "/5-gpm_post/up");
  }
  testing::TempDir dir_;
  std::string job_;
};

TEST_F(ArtifactFilesTest, ListsTheJobsRegularFilesButNotLinksOrFilesBeingWritten) {
  auto all = ListArtifactFiles(job_, "", 100);
  ASSERT_TRUE(all.ok()) << all.status().ToString();
  std::vector<std::string> paths;
  for (const ArtifactFile& f : all->files) paths.push_back(f.path);
  EXPECT_EQ(paths, (std::vector<std::string>{"5-gpm_post/gpm_post.ckpt", "6-eval/report.md",
                                             "6-eval/videos/book_standard_1000.mp4"}));
  EXPECT_FALSE(all->truncated);
  EXPECT_EQ(all->files[2].size, 1000);
  EXPECT_GT(all->files[2].mtime_ms, 1'600'000'000'000);
  auto videos = ListArtifactFiles(job_, "6-eval/videos", 100);
  ASSERT_TRUE(videos.ok());
  ASSERT_EQ(videos->files.size(), 1u);
  auto one = ListArtifactFiles(job_, "6-eval/report.md", 100);
  ASSERT_TRUE(one.ok());
  ASSERT_EQ(one->files.size(), 1u);
  auto cut = ListArtifactFiles(job_, "", 2);
  ASSERT_TRUE(cut.ok());
  EXPECT_EQ(cut->files.size(), 2u);
  EXPECT_TRUE(cut->truncated);
}

TEST_F(ArtifactFilesTest, RefusesPathsThatLeaveTheJobsFolderAndNamesThem) {
  for (const std::string bad :
       {"../secret", "6-eval/../../secret", "/etc/passwd", "6-eval//report.md", "./6-eval",
        "6-eval/videos/.trash_standard_1000.mp4", "6-eval/leak", "5-gpm_post/up/secret"}) {
    auto r = ResolveArtifactFile(job_, bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.status().code(), Code::kInvalidArgument) << bad << ": " << r.status().ToString();
    EXPECT_NE(r.status().message().find(bad), std::string::npos) << r.status().ToString();
  }
  auto listing = ListArtifactFiles(job_, "5-gpm_post/up", 100);
  EXPECT_FALSE(listing.ok());
  EXPECT_EQ(ResolveArtifactFile(job_, "6-eval/nothing.md").status().code(), Code::kNotFound);
  EXPECT_EQ(ResolveArtifactFile(job_, "6-eval").status().code(), Code::kNotFound);
  EXPECT_EQ(ListArtifactFiles(dir_.File("art/job-9"), "", 10).status().code(), Code::kNotFound);
}

TEST_F(ArtifactFilesTest, ReadsBoundedChunksAndSaysTheWholeSize) {
  auto a = ReadArtifactChunk(job_, "5-gpm_post/gpm_post.ckpt", 0, 4);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->bytes, "weig");
  EXPECT_EQ(a->size, 7);
  auto b = ReadArtifactChunk(job_, "5-gpm_post/gpm_post.ckpt", 4, 100);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->bytes, "hts");
  auto end = ReadArtifactChunk(job_, "5-gpm_post/gpm_post.ckpt", 7, 100);
  ASSERT_TRUE(end.ok());
  EXPECT_TRUE(end->bytes.empty());
  EXPECT_EQ(ReadArtifactChunk(job_, "5-gpm_post/gpm_post.ckpt", -1, 4).status().code(),
            Code::kInvalidArgument);
  EXPECT_EQ(ReadArtifactChunk(job_, "../secret", 0, 4).status().code(), Code::kInvalidArgument);
}

}  // namespace
}  // namespace wla3::coordinator
