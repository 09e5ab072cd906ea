// Annotation files (core/data/annotation.h): a round trip, and every kind of damage
// refused with Corruption naming what is wrong, the checksum recomputed where the damage
// must get past it to reach the header checks.
#include "wla3/data/annotation.h"

#include <gtest/gtest.h>

#include <cstring>

#include "wla3/common/file.h"
#include "wla3/common/hash.h"
#include "wla3/testing/support.h"

namespace wla3::data {
namespace {

// One folder for the whole test program, removed at its end.
std::string TempPath(const std::string& name) {
  static const testing::TempDir dir("wla3-annotation-test");
  return dir.File(name);
}

EpisodeAnnotation Small() {
  EpisodeAnnotation a;
  a.episode = "eraser_standard_g1_3.h5";
  a.transitions = 4;
  a.latent_dim = 3;
  a.feature_dim = 2;
  a.segment = 30;
  a.model_config = "wlam tiny";
  for (int i = 0; i < 12; ++i) a.z_bar.push_back(0.5f * i);
  for (int i = 0; i < 8; ++i) a.g.push_back(-1.0f * i), a.c_seg.push_back(2.0f * i);
  return a;
}

// A file with `header` as its JSON header, `floats` payload floats and a valid checksum.
std::string Forge(const std::string& header, size_t floats) {
  std::string out = "WLA3ANNO";
  const uint32_t version = 1, len = static_cast<uint32_t>(header.size());
  out.append(reinterpret_cast<const char*>(&version), 4);
  out.append(reinterpret_cast<const char*>(&len), 4);
  out += header;
  out.append(floats * sizeof(float), '\0');
  const uint64_t h = Hash64(out.data(), out.size());
  out.append(reinterpret_cast<const char*>(&h), 8);
  return out;
}

std::string ReadError(const std::string& bytes) {
  const std::string path = TempPath("forged.wlam");
  EXPECT_TRUE(WriteFileAtomic(path, bytes).ok());
  Expected<EpisodeAnnotation> a = ReadAnnotation(path);
  EXPECT_FALSE(a.ok());
  return a.ok() ? "" : a.status().ToString();
}

TEST(Annotation, RoundTripsEveryField) {
  const std::string path = TempPath("a.wlam");
  const EpisodeAnnotation a = Small();
  ASSERT_TRUE(WriteAnnotation(path, a).ok());
  Expected<EpisodeAnnotation> back = ReadAnnotation(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->episode, a.episode);
  EXPECT_EQ(back->transitions, 4);
  EXPECT_EQ(back->latent_dim, 3);
  EXPECT_EQ(back->feature_dim, 2);
  EXPECT_EQ(back->segment, 30);
  EXPECT_EQ(back->model_config, a.model_config);
  EXPECT_EQ(back->z_bar, a.z_bar);
  EXPECT_EQ(back->g, a.g);
  EXPECT_EQ(back->c_seg, a.c_seg);
}

TEST(Annotation, WritingArraysThatDoNotMatchTheDimsIsRefused) {
  EpisodeAnnotation a = Small();
  a.g.pop_back();
  Status s = WriteAnnotation(TempPath("bad.wlam"), a);
  EXPECT_EQ(s.code(), Code::kInvalidArgument) << s.ToString();
}

TEST(Annotation, ATruncatedFileFailsItsChecksum) {
  const std::string path = TempPath("cut.wlam");
  ASSERT_TRUE(WriteAnnotation(path, Small()).ok());
  std::string bytes = *ReadFile(path);
  bytes.resize(bytes.size() - 5);
  EXPECT_NE(ReadError(bytes).find("checksum"), std::string::npos);
}

TEST(Annotation, HeaderFieldsOfTheWrongTypeAreRefusedNotThrown) {
  const std::string e = ReadError(Forge(
      R"({"episode":"x","model_config":"m","transitions":"4","latent_dim":3,"feature_dim":2,"segment":30})",
      0));
  EXPECT_NE(e.find("transitions must be an integer"), std::string::npos) << e;
  EXPECT_NE(ReadError(Forge(R"({"episode":7,"model_config":"m"})", 0)).find("must be strings"),
            std::string::npos);
  EXPECT_NE(ReadError(Forge("[1,2]", 0)).find("not a JSON object"), std::string::npos);
}

TEST(Annotation, SizesThatWouldOverflowOrExhaustMemoryAreRefused) {
  // transitions * dims near 2^64 would wrap the size check; negative counts would too.
  for (const char* t : {"-1", "4294967297", "1000000000"}) {
    const std::string e =
        ReadError(Forge(std::string(R"({"episode":"x","model_config":"m","transitions":)") + t +
                            R"(,"latent_dim":3,"feature_dim":2,"segment":30})",
                        0));
    EXPECT_NE(e.find("transitions must be an integer in"), std::string::npos) << t << ": " << e;
  }
  const std::string e = ReadError(Forge(
      R"({"episode":"x","model_config":"m","transitions":4,"latent_dim":100000,"feature_dim":2,"segment":30})",
      0));
  EXPECT_NE(e.find("latent_dim and feature_dim"), std::string::npos) << e;
  // Right types, wrong payload length.
  EXPECT_NE(
      ReadError(
          Forge(
              R"({"episode":"x","model_config":"m","transitions":4,"latent_dim":3,"feature_dim":2,"segment":30})",
              27))
          .find("sizes do not match"),
      std::string::npos);
}

TEST(Annotation, AHeaderLengthPastTheEndIsRefused) {
  std::string bytes = Forge("{}", 0);
  const uint32_t huge = 0xFFFFFFF0u;
  std::memcpy(bytes.data() + 12, &huge, 4);
  const uint64_t h = Hash64(bytes.data(), bytes.size() - 8);
  std::memcpy(bytes.data() + bytes.size() - 8, &h, 8);
  EXPECT_NE(ReadError(bytes).find("header past the end"), std::string::npos);
}

}  // namespace
}  // namespace wla3::data
