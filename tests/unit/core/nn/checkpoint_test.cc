// Checkpoint round trip (bit-exact) and a corpus of damaged files, every one refused
// with a message that says which and why, leaving the model untouched.
#include "wla3/nn/checkpoint.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "wla3/nn/attention.h"
#include "wla3/tensor/rng.h"

namespace wla3::nn {
namespace {

namespace fs = std::filesystem;

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
void WriteAll(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

class CheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("wla3_ckpt_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
};

// A small model with trained optimiser state and EMA.
struct Model {
  explicit Model(uint64_t seed)
      : arena(seed),
        block(arena, "blk", {8, 2, 2, Activation::kGelu, 1e-5f}),
        opt(arena, {0.9f, 0.999f, 1e-8f, 0.01f, 1.0f}),
        ema(arena, 0.99f) {}
  void Train(int steps) {
    tensor::Rng rng(5);
    for (int i = 0; i < steps; ++i) {
      Tensor x = tensor::RandomNormal({2, 3, 8}, rng);
      arena.ZeroGrad();
      tensor::Tape tape;
      tape.Backward(tensor::MeanAll(tensor::Square(block.Forward(x))));
      opt.Step(1e-2f);
      ema.Update();
    }
  }
  ParameterArena arena;
  TransformerBlock block;
  AdamW opt;
  ParamEma ema;
};

const char kConfig[] = "transformer_block dim=8 heads=2 mlp=2";

TrainingState SomeState() {
  TrainingState s;
  s.step = 1234;
  tensor::Rng rng(77);
  rng.NextU64();
  s.rng_state.assign(rng.state().begin(), rng.state().end());
  s.data_cursor = std::string("epoch=3;offset=98765\0binary", 27);
  return s;
}

TEST_F(CheckpointTest, RoundTripIsBitExact) {
  Model a(1);
  a.Train(3);
  const std::string path = Path("ckpt.bin");
  ASSERT_TRUE(SaveCheckpoint(path, kConfig, a.arena, SomeState(), {&a.opt, &a.ema}).ok());
  EXPECT_FALSE(fs::exists(path + ".tmp." + std::to_string(::getpid())));

  Model b(2);  // different init
  TrainingState state;
  Status s = LoadCheckpoint(path, kConfig, b.arena, &state, {&b.opt, &b.ema});
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(0, std::memcmp(a.arena.data(), b.arena.data(), a.arena.size() * 4));
  EXPECT_EQ(a.opt.m(), b.opt.m());
  EXPECT_EQ(a.opt.v(), b.opt.v());
  EXPECT_EQ(a.opt.step(), b.opt.step());
  EXPECT_EQ(a.ema.values(), b.ema.values());
  EXPECT_EQ(state.step, 1234);
  EXPECT_EQ(state.rng_state, SomeState().rng_state);
  EXPECT_EQ(state.data_cursor, SomeState().data_cursor);
  EXPECT_EQ(a.arena.Hash(), b.arena.Hash());

  // Resumed training continues identically.
  a.Train(2);
  b.Train(2);
  EXPECT_EQ(a.arena.Hash(), b.arena.Hash());

  // Saving the loaded model reproduces the file byte for byte.
  const std::string again = Path("again.bin");
  Model c(3);
  ASSERT_TRUE(LoadCheckpoint(path, kConfig, c.arena, nullptr, {&c.opt, &c.ema}).ok());
  ASSERT_TRUE(SaveCheckpoint(again, kConfig, c.arena, SomeState(), {&c.opt, &c.ema}).ok());
  EXPECT_EQ(ReadAll(path), ReadAll(again));

  auto info = InspectCheckpoint(path);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->model_config, kConfig);
  EXPECT_EQ(info->params.size(), a.arena.params().size());
  EXPECT_TRUE(info->has_optimizer);
}

// Loads `bytes` into a fresh model and expects refusal with `code`, a message
// containing `needle`, and an untouched model.
void ExpectRefused(const std::string& path, const std::string& bytes, Code code,
                   const std::string& needle, const std::string& what) {
  WriteAll(path, bytes);
  Model m(42);
  const uint64_t before = m.arena.Hash();
  const std::vector<float> m_before = m.opt.m();
  TrainingState state;
  state.step = -7;
  Status s = LoadCheckpoint(path, kConfig, m.arena, &state, {&m.opt, &m.ema});
  EXPECT_FALSE(s.ok()) << what;
  EXPECT_EQ(s.code(), code) << what << ": " << s.ToString();
  EXPECT_NE(s.message().find(needle), std::string::npos) << what << ": " << s.ToString();
  EXPECT_NE(s.message().find(path), std::string::npos) << what << ": " << s.ToString();
  EXPECT_EQ(m.arena.Hash(), before) << what;
  EXPECT_EQ(m.opt.m(), m_before) << what;
  EXPECT_EQ(state.step, -7) << what;
}

TEST_F(CheckpointTest, DamagedCorpusIsRefused) {
  Model a(1);
  a.Train(1);
  const std::string good_path = Path("good.bin");
  ASSERT_TRUE(SaveCheckpoint(good_path, kConfig, a.arena, SomeState(), {&a.opt, &a.ema}).ok());
  const std::string good = ReadAll(good_path);
  const std::string bad = Path("bad.bin");

  // Truncation at every section boundary region and at a spread of offsets.
  for (size_t cut :
       {size_t(0), size_t(5), size_t(8), size_t(15), size_t(16), size_t(20), size_t(28),
        good.size() / 3, good.size() / 2, good.size() - 21, good.size() - 9, good.size() - 1}) {
    ExpectRefused(bad, good.substr(0, cut), Code::kCorruption, "",
                  "truncated at " + std::to_string(cut));
  }
  for (size_t cut = 16; cut < good.size(); cut += good.size() / 37 + 1) {
    ExpectRefused(bad, good.substr(0, cut), Code::kCorruption, "",
                  "truncated at " + std::to_string(cut));
  }
  // A flipped bit anywhere after the file header: a checksum, length or tag error.
  for (size_t pos = 16; pos < good.size(); pos += good.size() / 53 + 1) {
    std::string damaged = good;
    damaged[pos] = char(damaged[pos] ^ 0x10);
    ExpectRefused(bad, damaged, Code::kCorruption, "", "bit flip at " + std::to_string(pos));
  }
  // Specific damage with specific messages.
  {
    std::string d = good;
    d[0] = 'X';
    ExpectRefused(bad, d, Code::kCorruption, "bad magic", "magic");
  }
  {
    std::string d = good;
    d[8] = 9;
    ExpectRefused(bad, d, Code::kFailedPrecondition, "format version 9", "version");
  }
  {
    std::string d = good;
    d[good.size() / 2] ^= 1;  // inside PARM
    ExpectRefused(bad, d, Code::kCorruption, "checksum mismatch", "parm checksum");
  }
  ExpectRefused(bad, good.substr(0, good.size() - 20), Code::kCorruption, "truncated",
                "cut in END_");
  ExpectRefused(bad, good + "extra", Code::kCorruption, "after the END_", "trailing bytes");
  ExpectRefused(bad, "", Code::kCorruption, "truncated", "empty file");
  {
    Status s = LoadCheckpoint(Path("missing.bin"), kConfig, a.arena, nullptr);
    EXPECT_EQ(s.code(), Code::kNotFound) << s.ToString();
  }
}

TEST_F(CheckpointTest, MismatchedModelIsRefused) {
  Model a(1);
  const std::string path = Path("ckpt.bin");
  ASSERT_TRUE(SaveCheckpoint(path, kConfig, a.arena, SomeState(), {&a.opt, nullptr}).ok());
  const std::string good = ReadAll(path);
  {  // Wrong config string.
    Model m(2);
    Status s = LoadCheckpoint(path, "other config", m.arena, nullptr);
    EXPECT_EQ(s.code(), Code::kFailedPrecondition);
    EXPECT_NE(s.message().find("model config"), std::string::npos) << s.ToString();
  }
  {  // Different shapes.
    ParameterArena other(1);
    TransformerBlock wide(other, "blk", {16, 2, 2, Activation::kGelu, 1e-5f});
    Status s = LoadCheckpoint(path, kConfig, other, nullptr);
    EXPECT_EQ(s.code(), Code::kFailedPrecondition);
    EXPECT_NE(s.message().find("blk.ln1.weight"), std::string::npos) << s.ToString();
  }
  {  // Different parameter names.
    ParameterArena other(1);
    TransformerBlock renamed(other, "block", {8, 2, 2, Activation::kGelu, 1e-5f});
    Status s = LoadCheckpoint(path, kConfig, other, nullptr);
    EXPECT_EQ(s.code(), Code::kFailedPrecondition);
    EXPECT_NE(s.message().find("block.ln1.weight"), std::string::npos) << s.ToString();
  }
  {  // EMA requested but not saved.
    Model m(2);
    const uint64_t before = m.arena.Hash();
    Status s = LoadCheckpoint(path, kConfig, m.arena, nullptr, {&m.opt, &m.ema});
    EXPECT_EQ(s.code(), Code::kFailedPrecondition);
    EXPECT_NE(s.message().find("EMA"), std::string::npos) << s.ToString();
    EXPECT_EQ(m.arena.Hash(), before);
  }
}

TEST_F(CheckpointTest, UnwritableDirectoryIsAnIoError) {
  Model a(1);
  Status s = SaveCheckpoint(Path("no/such/dir/ckpt.bin"), kConfig, a.arena, SomeState());
  EXPECT_EQ(s.code(), Code::kIoError) << s.ToString();
}

}  // namespace
}  // namespace wla3::nn
