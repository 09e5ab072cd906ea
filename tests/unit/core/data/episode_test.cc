#include <gtest/gtest.h>

#include <hdf5.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "wla3/data/episode.h"

namespace wla3::data {
namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("wla3_data_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

Episode MakeG1(int T) {
  Episode ep;
  ep.num_steps = T;
  ep.attrs = {.embodiment = "agibot_g1", .family = "g1", .instruction = "put the eraser on the shelf",
              .task = "eraser", .setting = "standard", .arm = "left", .fps = 30, .success = true,
              .seed = 7};
  auto arr = [&](size_t cols) {
    Array<float> a{{static_cast<size_t>(T), cols}, {}};
    for (size_t i = 0; i < a.size(); ++i) a.data.push_back(0.01f * i);
    return a;
  };
  ep.arrays[kStateJointPosition] = arr(14);
  ep.arrays[kStateEffectorPosition] = arr(2);
  ep.arrays[kActionJointPosition] = arr(14);
  ep.arrays[kActionEffectorPosition] = arr(2);
  Array<uint8_t> img{{static_cast<size_t>(T), 8, 8, 3}, {}};
  for (size_t i = 0; i < img.size(); ++i) img.data.push_back(static_cast<uint8_t>(i * 7));
  ep.images["head"] = img;
  ep.depth["head"] = {{static_cast<size_t>(T), 8, 8}, std::vector<uint16_t>(T * 64, 800)};
  ep.primitive = {{static_cast<size_t>(T)}, std::vector<uint8_t>(T, 3)};
  ep.primitive_names = {"reach", "grasp", "lift", "transport", "place", "release", "retreat"};
  return ep;
}

TEST(Episode, RoundTripsEveryStreamAndAttribute) {
  const std::string path = TempPath("round.h5");
  const Episode ep = MakeG1(5);
  ASSERT_TRUE(WriteEpisode(path, ep).ok());
  auto back = ReadEpisode(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->attrs.instruction, ep.attrs.instruction);
  EXPECT_EQ(back->attrs.seed, 7);
  EXPECT_TRUE(back->attrs.success);
  EXPECT_FALSE(back->attrs.partial);
  EXPECT_EQ(back->num_steps, 5);
  EXPECT_EQ(back->arrays.at(kStateJointPosition).data, ep.arrays.at(kStateJointPosition).data);
  EXPECT_EQ(back->images.at("head").data, ep.images.at("head").data);
  EXPECT_EQ(back->depth.at("head").data, ep.depth.at("head").data);
  EXPECT_EQ(back->primitive_names, ep.primitive_names);
  auto r = EpisodeReader::Open(path);
  ASSERT_TRUE(r.ok());
  auto frame = r->ReadImageFrame("head", 2);
  ASSERT_TRUE(frame.ok());
  EXPECT_EQ(frame->dims, (std::vector<size_t>{8, 8, 3}));
  EXPECT_EQ(frame->data[0], ep.images.at("head").data[2 * 192]);
  EXPECT_TRUE(ValidateEpisodeFile(path).ok());
  std::filesystem::remove(path);
}

// Sets the root attribute format_version of an episode file, as an older writer left it.
void SetFormatVersion(const std::string& path, int32_t version) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const hid_t a = H5Aopen(f, "format_version", H5P_DEFAULT);
  ASSERT_GE(a, 0);
  ASSERT_GE(H5Awrite(a, H5T_NATIVE_INT32, &version), 0);
  H5Aclose(a);
  H5Fclose(f);
}

// Files are written in AgiBot World's layout (format 2): the body lift inside
// state/waist/position (pitch, lift) and quaternions x,y,z,w.
TEST(Episode, WritesAgiBotWorldsWaistAndQuaternionLayout) {
  const std::string path = TempPath("v2.h5");
  Episode ep = MakeG1(3);
  ep.arrays[kStateWaistPosition] = {{3, 2}, {0, 0.10f, 0, 0.11f, 0, 0.12f}};
  ep.arrays[kStateEndOrientation] = {{3, 2, 4}, std::vector<float>(24, 0.5f)};
  ep.attrs.format_version = 1;  // what a file was read as: the writer writes the current one
  ASSERT_TRUE(WriteEpisode(path, ep).ok());
  auto r = EpisodeReader::Open(path);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->attributes().format_version, 2);
  EXPECT_TRUE(r->Has(kStateWaistPosition));
  EXPECT_EQ(r->ReadFloat(kStateWaistPosition)->data, ep.arrays.at(kStateWaistPosition).data);
  EXPECT_TRUE(ValidateEpisodeFile(path).ok()) << ValidateEpisodeFile(path).problems[0];
  std::filesystem::remove(path);
}

// A format-1 file (state/lift/position, w,x,y,z quaternions) reads in the current layout,
// and a version this build does not know is refused with the reason.
TEST(Episode, AFormatOneFileReadsInTheCurrentLayout) {
  const std::string path = TempPath("v1.h5");
  Episode ep = MakeG1(2);
  ep.arrays["state/lift/position"] = {{2, 1}, {0.30f, 0.31f}};
  ep.arrays[kStateEndOrientation] = {{2, 2, 4},
                                     {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16}};
  ASSERT_TRUE(WriteEpisode(path, ep).ok());
  SetFormatVersion(path, 1);
  const std::string again = TempPath("v1-again.h5");
  {  // the readers close the file before its version is changed again
    auto r = EpisodeReader::Open(path);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_EQ(r->attributes().format_version, 1);
    EXPECT_TRUE(r->Has(kStateWaistPosition));
    EXPECT_FALSE(r->Has("state/lift/position"));
    EXPECT_EQ(*r->Shape(kStateWaistPosition), (std::vector<size_t>{2, 2}));
    auto waist = r->ReadFloat(kStateWaistPosition);
    ASSERT_TRUE(waist.ok()) << waist.status().ToString();
    EXPECT_EQ(waist->dims, (std::vector<size_t>{2, 2}));
    EXPECT_EQ(waist->data, (std::vector<float>{0, 0.30f, 0, 0.31f}));
    auto quat = r->ReadFloat(kStateEndOrientation);
    ASSERT_TRUE(quat.ok());
    EXPECT_EQ(quat->data,
              (std::vector<float>{2, 3, 4, 1, 6, 7, 8, 5, 10, 11, 12, 9, 14, 15, 16, 13}));
    EXPECT_TRUE(ValidateEpisodeFile(path).ok());
    // Read whole and written again, it is a format-2 file with the same values.
    auto whole = ReadEpisode(path);
    ASSERT_TRUE(whole.ok());
    ASSERT_TRUE(WriteEpisode(again, *whole).ok());
    auto r2 = EpisodeReader::Open(again);
    ASSERT_TRUE(r2.ok());
    EXPECT_EQ(r2->attributes().format_version, 2);
    EXPECT_EQ(r2->ReadFloat(kStateWaistPosition)->data, waist->data);
    EXPECT_EQ(r2->ReadFloat(kStateEndOrientation)->data, quat->data);
  }
  SetFormatVersion(path, 3);
  auto future = EpisodeReader::Open(path);
  ASSERT_FALSE(future.ok());
  EXPECT_NE(future.status().message().find("format_version 3 is not one this build reads"),
            std::string::npos)
      << future.status().ToString();
  std::filesystem::remove(path);
  std::filesystem::remove(again);
}

// A partial recording keeps its mark; files written before the attribute existed have
// none and read as whole.
TEST(Episode, PartialMarkRoundTripsAndIsAbsentFromOlderFiles) {
  const std::string path = TempPath("partial.h5");
  Episode ep = MakeG1(4);
  ep.attrs.success = false;
  ep.attrs.partial = true;
  ASSERT_TRUE(WriteEpisode(path, ep).ok());
  auto back = ReadEpisode(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(back->attrs.partial);
  EXPECT_FALSE(back->attrs.success);
  {
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    ASSERT_GE(H5Adelete(f, "partial"), 0);
    H5Fclose(f);
  }
  auto older = ReadEpisode(path);
  ASSERT_TRUE(older.ok()) << older.status().ToString();
  EXPECT_FALSE(older->attrs.partial);
  std::filesystem::remove(path);
}

// An expert takeover's recording says at which step of the policy's episode it starts;
// a recording from the scene's start has no such attribute, and a negative one is refused.
TEST(Episode, TakeoverStepRoundTripsAndANegativeOneIsCorrupt) {
  const std::string path = TempPath("takeover.h5");
  Episode ep = MakeG1(4);
  ASSERT_TRUE(WriteEpisode(path, ep).ok());
  auto whole = ReadEpisode(path);
  ASSERT_TRUE(whole.ok()) << whole.status().ToString();
  EXPECT_EQ(whole->attrs.takeover_step, 0);
  {
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    EXPECT_EQ(H5Aexists(f, "takeover_step"), 0);
    H5Fclose(f);
  }
  ep.attrs.takeover_step = 70;
  ASSERT_TRUE(WriteEpisode(path, ep).ok());
  auto back = ReadEpisode(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->attrs.takeover_step, 70);
  {
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const hid_t a = H5Aopen(f, "takeover_step", H5P_DEFAULT);
    const int64_t negative = -3;
    ASSERT_GE(H5Awrite(a, H5T_NATIVE_INT64, &negative), 0);
    H5Aclose(a);
    H5Fclose(f);
  }
  auto bad = ReadEpisode(path);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), Code::kCorruption);
  EXPECT_NE(bad.status().message().find("takeover_step"), std::string::npos);
  std::filesystem::remove(path);
}

TEST(Episode, HumanEpisodeHasNoStateKeysAtAll) {
  const std::string path = TempPath("human.h5");
  Episode ep = MakeG1(4);
  ep.attrs.family = "human";
  ep.attrs.embodiment = "human_hand";
  ep.arrays.clear();
  ep.depth.clear();
  ASSERT_TRUE(WriteEpisode(path, ep).ok());
  auto r = EpisodeReader::Open(path);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->Has(kStateJointPosition));
  EXPECT_EQ(r->ReadFloat(kStateJointPosition).status().code(), Code::kNotFound);
  EXPECT_TRUE(ValidateEpisodeFile(path).ok());
  std::filesystem::remove(path);
}

TEST(Episode, ValidatorNamesAMissingRequiredStream) {
  const std::string path = TempPath("missing.h5");
  Episode ep = MakeG1(4);
  ep.arrays.erase(kActionJointPosition);
  ASSERT_TRUE(WriteEpisode(path, ep).ok());
  const auto rep = ValidateEpisodeFile(path);
  ASSERT_FALSE(rep.ok());
  EXPECT_NE(rep.problems[0].find("action/joint/position"), std::string::npos);
  std::filesystem::remove(path);
}

TEST(Episode, WriterRejectsRowsThatDisagreeWithNumSteps) {
  Episode ep = MakeG1(4);
  ep.num_steps = 5;
  EXPECT_EQ(WriteEpisode(TempPath("bad.h5"), ep).code(), Code::kInvalidArgument);
}

TEST(Episode, TruncatedFileIsReportedAsCorruption) {
  const std::string path = TempPath("trunc.h5");
  ASSERT_TRUE(WriteEpisode(path, MakeG1(20)).ok());
  std::filesystem::resize_file(path, std::filesystem::file_size(path) / 2);
  const auto rep = ValidateEpisodeFile(path);
  ASSERT_FALSE(rep.ok());
  EXPECT_NE(rep.problems[0].find("corruption"), std::string::npos) << rep.problems[0];
  std::filesystem::remove(path);
}

TEST(Episode, FlippedBytesInAnImageChunkAreCaught) {
  const std::string path = TempPath("flip.h5");
  ASSERT_TRUE(WriteEpisode(path, MakeG1(20), {.deflate_level = 0}).ok());
  // Overwrite bytes near the end (chunked image/depth data); the Fletcher-32
  // checksum on every frame chunk must catch it.
  const auto size = std::filesystem::file_size(path);
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    for (std::streamoff off = size / 3; off < static_cast<std::streamoff>(2 * size / 3); off += 97) {
      f.seekp(off);
      f.put('\x5a');
    }
  }
  EXPECT_FALSE(ValidateEpisodeFile(path).ok());
  std::filesystem::remove(path);
}

TEST(Episode, MissingFileIsNotFound) {
  EXPECT_EQ(EpisodeReader::Open("/nonexistent/ep.h5").status().code(), Code::kNotFound);
}

}  // namespace
}  // namespace wla3::data
