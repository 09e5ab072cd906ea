// WLAM data pipeline, training through the TrainingLoop, annotation and probes.
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "wla3/collective/transport/inproc.h"
#include "wla3/data/episode.h"
#include "wla3/dds/participant.h"
#include "wla3/jobs/stage_schema.h"
#include "wla3/stages/annotate_stage.h"
#include "wla3/stages/probe_stage.h"
#include "wla3/stages/stage_registry.h"
#include "wla3/stages/wlam_stage.h"
#include "wla3/testing/support.h"

namespace wla3::stages {
namespace {

constexpr int kSize = 16;

// A fresh folder under the system temp dir, removed on destruction.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name)
      : path_((std::filesystem::temp_directory_path() /
               (name + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter_++)))
                  .string()) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  static inline int counter_ = 0;
  std::string path_;
};

// A bright square moving across a dark frame, shifted per camera; state following it.
WlamEpisode SyntheticEpisode(const std::string& family, int steps, int seed) {
  WlamEpisode ep;
  ep.path = family + "_" + std::to_string(seed) + ".h5";
  ep.attrs.family = family;
  ep.attrs.seed = seed;
  ep.attrs.embodiment = family == "g1"      ? "agibot_g1"
                        : family == "human" ? "human_hand"
                                            : "umi_gripper";
  ep.profile = wlam::EmbodimentIndex(ep.attrs.embodiment);
  ep.steps = steps;
  const size_t frame = kSize * kSize;
  for (int s = 0; s < wlam::kNumCameraSlots; ++s) {
    const bool has = family == "g1" || (family == "human" ? s == 0 : s == 2);
    if (!has) continue;
    ep.images[s].assign(steps * frame * 3, 20);
    if (family == "g1") ep.depth[s].assign(steps * frame, 0);
    for (int t = 0; t < steps; ++t) {
      const int x0 = (t + 3 * s + seed) % (kSize - 4), y0 = (t / 2 + s) % (kSize - 4);
      for (int y = y0; y < y0 + 4; ++y)
        for (int x = x0; x < x0 + 4; ++x) {
          for (int c = 0; c < 3; ++c)
            ep.images[s][(t * frame + y * kSize + x) * 3 + c] = uint8_t(80 + 60 * c);
          if (family == "g1") ep.depth[s][t * frame + y * kSize + x] = 600;
        }
      if (family == "g1")
        for (size_t p = 0; p < frame; ++p)
          if (ep.depth[s][t * frame + p] == 0) ep.depth[s][t * frame + p] = 1200;
    }
  }
  if (family != "human") {
    ep.state.assign(steps * wlam::kStateDim, 0.0f);
    ep.state_dims.assign(wlam::kStateDim, 0.0f);
    const int begin = family == "g1" ? 0 : 22, end = family == "g1" ? 22 : 30;
    for (int j = begin; j < end; ++j) ep.state_dims[j] = 1;
    for (int t = 0; t < steps; ++t)
      for (int j = begin; j < end; ++j)
        ep.state[t * wlam::kStateDim + j] = 0.05f * t * (1 + j % 3) + 0.1f * seed;
  }
  ep.labels.resize(steps);
  for (int t = 0; t < steps; ++t) ep.labels[t] = static_cast<uint8_t>(t * 3 / steps);
  if (family == "g1") {
    ep.action_change.resize(steps * kProbeActionDim);
    for (int t = 0; t < steps; ++t)
      for (int j = 0; j < kProbeActionDim; ++j)
        ep.action_change[t * kProbeActionDim + j] = 0.01f * (t % 5);
  }
  return ep;
}

WlamDataset SyntheticDataset(int flow_h) {
  std::vector<WlamEpisode> eps = {SyntheticEpisode("g1", 24, 0), SyntheticEpisode("human", 24, 1),
                                  SyntheticEpisode("umi", 24, 2), SyntheticEpisode("g1", 24, 3)};
  WlamDatasetOptions o;
  o.flow_h = flow_h;
  Expected<WlamDataset> ds = WlamDataset::FromEpisodes(std::move(eps), kSize, o);
  EXPECT_TRUE(ds.ok()) << ds.status().ToString();
  return std::move(*ds);
}

WlamTrainOptions TinyOptions() {
  WlamTrainOptions o;
  o.model.image_size = kSize;
  o.model.patch = 8;
  o.model.dim = 32;
  o.model.num_heads = 2;
  o.model.encoder_layers = 1;
  o.model.decoder_layers = 1;
  o.model.mlp_ratio = 2;
  o.h_min = o.h_max = 2;
  o.model.max_offset = 2;  // what the wlam stage sets for h_max 2
  o.global_batch = 8;
  o.seed = 3;
  return o;
}

TEST(WlamDataset, ReadsARecordedEpisodeFile) {
  ScratchDir dir("wlam-ds");
  data::Episode ep;
  const int T = 6;
  ep.num_steps = T;
  ep.attrs = {.embodiment = "agibot_g1",
              .family = "g1",
              .instruction = "put the eraser on the shelf",
              .task = "eraser",
              .setting = "standard",
              .arm = "left",
              .fps = 30,
              .success = true,
              .seed = 4};
  auto arr = [&](std::vector<size_t> dims, float scale) {
    data::Array<float> a{dims, {}};
    for (size_t i = 0; i < a.size(); ++i) a.data.push_back(scale * float(i));
    return a;
  };
  ep.arrays[data::kStateJointPosition] = arr({T, 14}, 0.01f);
  ep.arrays[data::kStateEffectorPosition] = arr({T, 2}, 0.001f);
  ep.arrays[data::kStateEndPosition] = arr({T, 2, 3}, 0.02f);
  ep.arrays[data::kActionJointPosition] = arr({T, 14}, 0.02f);
  ep.arrays[data::kActionEffectorPosition] = arr({T, 2}, 0.002f);
  for (const char* cam : {"head", "hand_right"}) {
    data::Array<uint8_t> img{{T, kSize, kSize, 3}, {}};
    for (size_t i = 0; i < img.size(); ++i) img.data.push_back(static_cast<uint8_t>((i * 7) % 251));
    ep.images[cam] = img;
    ep.depth[cam] = {{T, kSize, kSize}, std::vector<uint16_t>(T * kSize * kSize, 800)};
  }
  ep.primitive = {{T}, {0, 0, 1, 1, 2, 2}};
  ep.primitive_names = {"reach", "grasp", "lift", "transport", "place", "release", "retreat"};
  ASSERT_TRUE(data::WriteEpisode(dir.File("ep.h5"), ep).ok());
  WlamDatasetOptions dso;
  dso.flow_h = 1;
  Expected<WlamDataset> ds = WlamDataset::Load(dir.path(), dso);
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  ASSERT_EQ(ds->episodes().size(), 1u);
  const WlamEpisode& w = ds->episodes()[0];
  EXPECT_EQ(ds->image_size(), kSize);
  EXPECT_TRUE(w.HasCamera(0));
  EXPECT_FALSE(w.HasCamera(1));
  EXPECT_TRUE(w.HasCamera(2));
  EXPECT_EQ(w.flow[0].size(), size_t(T - 1) * kSize * kSize * 2);
  EXPECT_TRUE(w.flow[1].empty());
  for (int j = 0; j < wlam::kStateDim; ++j) EXPECT_EQ(w.state_dims[j], j < 22 ? 1.0f : 0.0f) << j;
  // Row 1 of the joints is 0.01 * (14..27); the effector sits in dims 14..15.
  EXPECT_FLOAT_EQ(w.state[1 * wlam::kStateDim + 0], 0.14f);
  EXPECT_FLOAT_EQ(w.state[1 * wlam::kStateDim + 15], 0.003f);
  // Commanded change = action - state.
  EXPECT_NEAR(w.action_change[2 * kProbeActionDim + 3], 0.02f * 31 - 0.01f * 31, 1e-6);
  EXPECT_EQ(w.labels, (std::vector<uint8_t>{0, 0, 1, 1, 2, 2}));

  // One transition through the batch: recorded masks, depth in metres.
  nn::ParameterArena arena(1);
  wlam::WlamOptions mo = TinyOptions().model;
  wlam::WlamModel model(arena, mo);
  wlam::TransitionBatch b(mo, 1);
  ds->Fill(w, 2, 1, model, &b, 0);
  EXPECT_EQ(b.camera_recorded[0][0], 1.0f);
  EXPECT_EQ(b.camera_recorded[1][0], 0.0f);
  EXPECT_EQ(b.flow_recorded[2][0], 1.0f);
  EXPECT_FLOAT_EQ(b.depth1[0][5], 0.8f);
  EXPECT_EQ(b.state_recorded[0], 1.0f);
  EXPECT_FLOAT_EQ(b.image0[0][0], float((2 * kSize * kSize * 3 * 7) % 251) / 255.0f);

  // A partial recording beside it: loaded by default, skipped with whole_only (the probe).
  ep.attrs.success = false;
  ep.attrs.partial = true;
  ASSERT_TRUE(data::WriteEpisode(dir.File("ep-partial.h5"), ep).ok());
  Expected<WlamDataset> both = WlamDataset::Load(dir.path(), dso);
  ASSERT_TRUE(both.ok()) << both.status().ToString();
  EXPECT_EQ(both->episodes().size(), 2u);
  dso.whole_only = true;
  Expected<WlamDataset> whole = WlamDataset::Load(dir.path(), dso);
  ASSERT_TRUE(whole.ok()) << whole.status().ToString();
  ASSERT_EQ(whole->episodes().size(), 1u);
  EXPECT_FALSE(whole->episodes()[0].attrs.partial);
}

// The state target is the h-step change in units of its own spread: the synthetic
// state moves 0.05 (1 + j % 3) per step, so its h-step change is that times h exactly.
TEST(WlamDataset, TheStateTargetIsTheChangeInUnitsOfItsSpread) {
  WlamDataset ds = SyntheticDataset(1);
  float mean[wlam::kStateDim], sd[wlam::kStateDim], change[wlam::kStateDim];
  ds.StateStatistics(mean, sd);
  ds.StateChangeStatistics(2, sd, change);
  for (int j = 0; j < 30; ++j) EXPECT_NEAR(change[j], 0.1f * (1 + j % 3), 1e-5f) << j;
  EXPECT_EQ(change[31], 1.0f);  // nobody records dim 31
  nn::ParameterArena arena(1);
  wlam::WlamOptions mo = TinyOptions().model;
  wlam::WlamModel model(arena, mo);
  model.SetStateStatistics(mean, sd);
  model.SetStateChangeStatistics(2, change);
  float one_step[wlam::kStateDim];
  ds.StateChangeStatistics(1, sd, one_step);
  for (int j = 0; j < 30; ++j) EXPECT_NEAR(one_step[j], 0.05f * (1 + j % 3), 1e-5f) << j;
  model.SetStateChangeStatistics(1, one_step);
  wlam::TransitionBatch b(mo, 3);
  ds.Fill(ds.episodes()[0], 3, 2, model, &b, 0);  // g1: dims 0..21
  ds.Fill(ds.episodes()[1], 3, 2, model, &b, 1);  // human: no state
  ds.Fill(ds.episodes()[0], 3, 1, model, &b, 2);  // one step, in one-step units
  for (int j = 0; j < 22; ++j) EXPECT_NEAR(b.state_change[j], 1.0f, 1e-5f) << j;
  for (int j = 22; j < wlam::kStateDim; ++j) EXPECT_EQ(b.state_change[j], 0.0f) << j;
  for (int j = 0; j < wlam::kStateDim; ++j) EXPECT_EQ(b.state_change[wlam::kStateDim + j], 0.0f);
  for (int j = 0; j < 22; ++j)
    EXPECT_NEAR(b.state_change[2 * wlam::kStateDim + j], 1.0f, 1e-5f) << "h = 1, dim " << j;
  // A dim that barely moves is floored at 1e-2 of the state's spread, not amplified.
  float still_sd[wlam::kStateDim];
  for (float& v : still_sd) v = 1000.0f;
  ds.StateChangeStatistics(2, still_sd, change);
  EXPECT_FLOAT_EQ(change[0], 10.0f);
}

// The coarse flow target is the flow averaged over each patch, in units of the root
// mean square of that average for the sample's embodiment and camera.
TEST(WlamDataset, ThePatchFlowTargetIsThePatchMeanInUnitsOfItsSpread) {
  WlamDataset ds = SyntheticDataset(2);
  float rms[wlam::kNumEmbodiments * wlam::kNumCameraSlots];
  ds.FlowPatchStatistics(8, rms);
  // Recomputed here from the cached flow (1/256 px, HW2) of every episode.
  const int grid = kSize / 8;
  std::array<double, wlam::kNumEmbodiments * wlam::kNumCameraSlots> sq{}, count{};
  for (const WlamEpisode& ep : ds.episodes())
    for (int s = 0; s < wlam::kNumCameraSlots; ++s) {
      const size_t pairs = ep.flow[s].size() / (kSize * kSize * 2);
      for (size_t t = 0; t < pairs; ++t)
        for (int cell = 0; cell < grid * grid; ++cell)
          for (int c = 0; c < 2; ++c) {
            double sum = 0;
            for (int y = 0; y < 8; ++y)
              for (int x = 0; x < 8; ++x) {
                const int py = (cell / grid) * 8 + y, px = (cell % grid) * 8 + x;
                sum += ep.flow[s][((t * kSize + py) * kSize + px) * 2 + c] / 256.0;
              }
            sq[ep.profile * 3 + s] += (sum / 64) * (sum / 64);
            count[ep.profile * 3 + s] += 1;
          }
    }
  for (int k = 0; k < wlam::kNumEmbodiments * wlam::kNumCameraSlots; ++k) {
    if (count[k] == 0) {
      EXPECT_EQ(rms[k], 1.0f) << k;  // nobody records this camera
      continue;
    }
    EXPECT_NEAR(rms[k], std::max(1e-3, std::sqrt(sq[k] / count[k])), 1e-4) << k;
    EXPECT_GT(rms[k], 0.01f) << k;  // the square moves
  }
  EXPECT_EQ(rms[1 * 3 + 1], 1.0f);  // human: no left wrist
  nn::ParameterArena arena(1);
  wlam::WlamOptions mo = TinyOptions().model;
  wlam::WlamModel model(arena, mo);
  model.SetFlowPatchStatistics(rms);
  wlam::TransitionBatch b(mo, 2);
  ds.Fill(ds.episodes()[1], 3, 2, model, &b, 0);  // human, head only
  ds.Fill(ds.episodes()[1], 3, 1, model, &b, 1);  // h != flow_h: no flow target
  const int hw = kSize * kSize, cells = grid * grid * 2;
  double energy = 0;
  for (int cell = 0; cell < grid * grid; ++cell)
    for (int c = 0; c < 2; ++c) {
      double sum = 0;  // b.flow is CHW in units of kFlowUnitPixels
      for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 8; ++x)
          sum += b.flow[0][c * hw + ((cell / grid) * 8 + y) * kSize + (cell % grid) * 8 + x];
      const double expected = sum / 64 * wlam::kFlowUnitPixels / rms[1 * 3 + 0];
      EXPECT_NEAR(b.flow_patch[0][cell * 2 + c], expected, 1e-4) << cell << " " << c;
      energy += expected * expected;
    }
  EXPECT_GT(energy, 0.0);
  for (int k = 0; k < cells; ++k) EXPECT_EQ(b.flow_patch[0][cells + k], 0.0f);
  for (int k = 0; k < cells; ++k) EXPECT_EQ(b.flow_patch[2][k], 0.0f);  // not recorded
}

TEST(WlamTrainModel, SamplesAndDrawsArePureFunctionsOfSeedStepAndIndex) {
  WlamDataset ds = SyntheticDataset(2);
  WlamTrainModel a(&ds, TinyOptions()), b(&ds, TinyOptions());
  int differ = 0;
  for (int64_t step = 0; step < 4; ++step)
    for (int64_t k = 0; k < 8; ++k) {
      WlamTrainModel::Draw x = a.DrawSample(step, k), y = b.DrawSample(step, k);
      EXPECT_EQ(x.episode, y.episode);
      EXPECT_EQ(x.t, y.t);
      EXPECT_EQ(x.delta, y.delta);
      EXPECT_EQ(x.mask.camera, y.mask.camera);
      EXPECT_EQ(x.mask.state, y.mask.state);
      EXPECT_EQ(x.delta, 1);  // h = 2: the only shift with 0 < delta < h
      EXPECT_GE(x.mask.kept(), 1);
      const wlam::StreamMask rec = ds.episodes()[x.episode].Streams(TinyOptions().model);
      EXPECT_LE(x.mask.kept(), rec.kept());
      differ += x.mask.kept() < rec.kept() ? 1 : 0;
    }
  EXPECT_GT(differ, 0);  // dropout does drop streams
  WlamTrainOptions no_dropout = TinyOptions();
  no_dropout.dropout = false;
  WlamTrainModel c(&ds, no_dropout);
  for (int64_t k = 0; k < 8; ++k) {
    WlamTrainModel::Draw x = c.DrawSample(0, k);
    EXPECT_EQ(x.mask.kept(), ds.episodes()[x.episode].Streams(no_dropout.model).kept());
  }
}

// The overlap consistency's shift: delta is uniform over 0 < delta < h (paper §3.1), and
// both windows, t -> t + h and t + delta -> t + delta + h, lie inside the episode.
TEST(WlamTrainModel, TheOverlapShiftIsUniformBelowTheOffsetAndBothWindowsFitTheEpisode) {
  WlamDataset ds = SyntheticDataset(4);
  WlamTrainOptions o = TinyOptions();
  o.h_min = o.h_max = 4;
  WlamTrainModel m(&ds, o);
  std::array<int, 4> seen = {0, 0, 0, 0};
  const int draws = 600;
  for (int64_t k = 0; k < draws; ++k) {
    const WlamTrainModel::Draw d = m.DrawSample(k / 8, k % 8);
    ASSERT_GE(d.delta, 1) << k;
    ASSERT_EQ(d.h, 4) << k;
    ASSERT_LT(d.delta, d.h) << k;
    ++seen[static_cast<size_t>(d.delta)];
    EXPECT_LT(d.t + d.delta + d.h, ds.episodes()[static_cast<size_t>(d.episode)].steps) << k;
  }
  for (int delta = 1; delta < 4; ++delta)
    EXPECT_NEAR(seen[static_cast<size_t>(delta)] / static_cast<double>(draws), 1.0 / 3, 0.07)
        << "delta " << delta;
  o.overlap = false;  // no consistency term: no second window
  WlamTrainModel plain(&ds, o);
  for (int64_t k = 0; k < 16; ++k) EXPECT_EQ(plain.DrawSample(0, k).delta, 0);
  o.overlap = true;
  o.h_min = o.h_max = 1;  // no 0 < delta < 1
  WlamTrainModel one(&ds, o);
  for (int64_t k = 0; k < 16; ++k) EXPECT_EQ(one.DrawSample(0, k).delta, 0);
}

// The paper's objective is an expectation over offsets: h is drawn per sample, uniform
// over h_min..h_max, with the shift drawn below the sample's own h, and both windows of
// the longest offset fit the episode.
TEST(WlamTrainModel, TheOffsetIsDrawnUniformlyFromItsRangePerSample) {
  WlamDataset ds = SyntheticDataset(3);
  WlamTrainOptions o = TinyOptions();
  o.h_min = 1, o.h_max = 3;
  WlamTrainModel m(&ds, o);
  std::array<int, 4> seen = {0, 0, 0, 0};
  const int draws = 900;
  for (int64_t k = 0; k < draws; ++k) {
    const WlamTrainModel::Draw d = m.DrawSample(k / 8, k % 8);
    ASSERT_GE(d.h, 1) << k;
    ASSERT_LE(d.h, 3) << k;
    ++seen[static_cast<size_t>(d.h)];
    if (d.h == 1) {
      EXPECT_EQ(d.delta, 0) << k;
    } else {
      EXPECT_GE(d.delta, 1) << k;
      EXPECT_LT(d.delta, d.h) << k;
    }
    EXPECT_LT(d.t + d.delta + d.h, ds.episodes()[static_cast<size_t>(d.episode)].steps) << k;
  }
  for (int h = 1; h <= 3; ++h)
    EXPECT_NEAR(seen[static_cast<size_t>(h)] / static_cast<double>(draws), 1.0 / 3, 0.06)
        << "h " << h;
  // The offset is drawn after the transition and the stream mask: a fixed offset
  // draws the same transitions and masks.
  o.h_min = o.h_max = 3;
  WlamTrainModel fixed(&ds, o);
  for (int64_t k = 0; k < 16; ++k) {
    EXPECT_EQ(fixed.DrawSample(1, k).t, m.DrawSample(1, k).t) << k;
    EXPECT_EQ(fixed.DrawSample(1, k).mask.kept(), m.DrawSample(1, k).mask.kept()) << k;
    EXPECT_EQ(fixed.DrawSample(1, k).h, 3) << k;
  }
}

// The model keeps the change spread of every offset it trains on, and of h = 1 whatever
// the range, so an annotation (h = 1) sees one-step changes in one-step units. The
// synthetic state moves 0.05 (1 + j % 3) a step: its h-step spread is h times that.
TEST(WlamTrainModel, KeepsTheChangeSpreadOfEveryOffsetUpToTheLongest) {
  WlamDataset ds = SyntheticDataset(3);
  WlamTrainOptions o = TinyOptions();
  o.h_min = 2, o.h_max = 3;
  WlamTrainModel m(&ds, o);
  ASSERT_EQ(m.model().options().max_offset, 3);
  for (int h = 1; h <= 3; ++h)
    for (int j = 0; j < 30; ++j)
      EXPECT_NEAR(m.model().state_change_std(h)[j], 0.05f * h * (1 + j % 3), 1e-5f)
          << "h " << h << ", dim " << j;
  // The checkpoint's config names the rows, so a loaded model has them all.
  Expected<wlam::WlamOptions> back =
      wlam::WlamOptions::FromConfigString(m.model().options().ConfigString());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->max_offset, 3);
}

TEST(WlamTraining, TinyTrainingThroughTheLoopLowersEveryLossTerm) {
  WlamDataset ds = SyntheticDataset(2);
  WlamTrainOptions o = TinyOptions();
  o.beta = 0.01f;
  o.lambda_overlap = 1.0f;
  WlamTrainModel model(&ds, o);
  collective::InprocHub hub;
  std::unique_ptr<collective::Transport> t = hub.Join(1, 0);
  TrainingLoopOptions lo;
  lo.steps = 40;
  lo.global_batch = o.global_batch;
  lo.branch_weights = o.BranchWeights();
  lo.normalise = false;
  lo.learning_rate = 3e-3f;
  lo.membership.initial_world = 1;
  lo.membership.min_world = 1;
  lo.membership.max_world = 1;
  std::vector<std::vector<float>> losses;
  TrainingLoop loop(&model, t.get(), lo);
  Expected<TrainingResult> r =
      loop.Run({}, [&](const StepReport& s) { losses.push_back(s.branch_loss); });
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(losses.size(), 40u);
  for (int b = 0; b < wlam::kNumBranches; ++b) {
    double first = 0, last = 0;
    for (int i = 0; i < 8; ++i) first += losses[i][b], last += losses[32 + i][b];
    EXPECT_LT(last, first) << wlam::BranchName(b) << ": first 8 steps " << first / 8 << ", last 8 "
                           << last / 8;
  }
}

// Writes the synthetic episode's head camera as a human-family episode file.
void WriteHumanEpisode(const WlamEpisode& ep, const std::string& path) {
  data::Episode out;
  out.num_steps = ep.steps;
  out.attrs.embodiment = "human_hand";
  out.attrs.family = "human";
  out.attrs.task = "eraser";
  out.attrs.setting = "standard";
  out.attrs.seed = ep.attrs.seed;
  out.images["head"].dims = {size_t(ep.steps), size_t(kSize), size_t(kSize), 3};
  out.images["head"].data = ep.images[0];
  out.arrays[data::kTimestamp].dims = {size_t(ep.steps)};
  for (int t = 0; t < ep.steps; ++t) out.arrays[data::kTimestamp].data.push_back(t / 30.0f);
  ASSERT_TRUE(data::WriteEpisode(path, out).ok()) << path;
}

class NullReporter final : public Reporter {
 public:
  void Progress(int64_t, int64_t, const Metrics&) override {}
  void Log(const std::string& line) override { logs.push_back(line); }
  void Checkpoint(int64_t step, const std::string& path) override { checkpoints[step] = path; }
  std::vector<std::string> logs;
  std::map<int64_t, std::string> checkpoints;
};

// Runs the wlam stage (tiny widths, 12 steps of 4) on `data`, one rank in this process.
Expected<nlohmann::json> RunWlamStage(const std::string& data, const std::string& artifacts,
                                      const std::string& resume, int64_t resume_step,
                                      NullReporter* reporter, bool probe_holdout = true) {
  const jobs::StageSchema* schema = jobs::FindStageSchema("wlam");
  StageContext ctx;
  for (const auto& o : schema->options) ctx.options.Set(o.name, o.DefaultFor("tiny"));
  ctx.options.Set("data", data);
  ctx.options.Set("probe_holdout", probe_holdout);
  ctx.options.Set("steps", int64_t{12});
  ctx.options.Set("global_batch", int64_t{4});
  ctx.attempt.job_id = "test";
  ctx.attempt.attempt_id = artifacts;
  ctx.attempt.stage_kind = ctx.attempt.stage_name = "wlam";
  ctx.attempt.seed = 5;
  ctx.attempt.artifact_dir = artifacts;
  ctx.attempt.resume_path = resume;
  ctx.attempt.resume_step = resume_step;
  dds::ParticipantOptions dds_options;
  dds_options.domain = testing::UniqueDomain();
  dds_options.profile = "local";
  ctx.open_transport = collective::TransportFactoryFor(&dds_options);
  CancellationToken cancel;
  ctx.reporter = reporter;
  ctx.cancel = &cancel;
  WLA3_ASSIGN_OR_RETURN(std::unique_ptr<Stage> stage, StageRegistry::Builtin().Create("wlam"));
  WLA3_ASSIGN_OR_RETURN(std::string result, stage->Run(ctx));
  return nlohmann::json::parse(result);
}

TEST(WlamStage, AResumedAttemptContinuesBitwiseAsTheUninterruptedRun) {
  ScratchDir dir("wlam-resume");
  std::filesystem::create_directories(dir.File("eps"));
  for (int seed : {0, 1, 2})
    WriteHumanEpisode(SyntheticEpisode("human", 24, seed),
                      dir.File("eps/eraser_standard_human_" + std::to_string(seed) + ".h5"));
  NullReporter full_reporter;
  Expected<nlohmann::json> full =
      RunWlamStage(dir.File("eps"), dir.File("full"), "", 0, &full_reporter);
  ASSERT_TRUE(full.ok()) << full.status().ToString();
  ASSERT_TRUE(full_reporter.checkpoints.count(6)) << "no checkpoint at step 6";
  // From the step-6 checkpoint: parameters, AdamW moments and the loop state.
  NullReporter resumed_reporter;
  Expected<nlohmann::json> resumed = RunWlamStage(
      dir.File("eps"), dir.File("resumed"), full_reporter.checkpoints[6], 6, &resumed_reporter);
  ASSERT_TRUE(resumed.ok()) << resumed.status().ToString();
  EXPECT_EQ((*resumed)["param_hash"], (*full)["param_hash"]);
  EXPECT_EQ((*resumed)["steps"], 12);
  for (const std::string& line : resumed_reporter.logs)
    EXPECT_EQ(line.find("fresh"), std::string::npos) << line;  // nothing restarted
}

// By default pre-training leaves the probe's test episodes out (seed % 3 == 2 of seeds
// 0..2: one), so a probe of the WLAM is scored on frames it never saw; a WLAM that only
// annotates for a policy trains on all three.
TEST(WlamStage, LeavesTheProbesTestEpisodesOutOfPreTrainingUnlessTold) {
  ScratchDir dir("wlam-holdout");
  std::filesystem::create_directories(dir.File("eps"));
  for (int seed : {0, 1, 2})
    WriteHumanEpisode(SyntheticEpisode("human", 24, seed),
                      dir.File("eps/eraser_standard_human_" + std::to_string(seed) + ".h5"));
  NullReporter held;
  Expected<nlohmann::json> r = RunWlamStage(dir.File("eps"), dir.File("held"), "", 0, &held);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ((*r)["episodes"], 2);
  EXPECT_EQ((*r)["held_out_episodes"], 1);
  NullReporter all;
  Expected<nlohmann::json> every =
      RunWlamStage(dir.File("eps"), dir.File("all"), "", 0, &all, /*probe_holdout=*/false);
  ASSERT_TRUE(every.ok()) << every.status().ToString();
  EXPECT_EQ((*every)["episodes"], 3);
  EXPECT_EQ((*every)["held_out_episodes"], 0);
  EXPECT_NE((*every)["param_hash"], (*r)["param_hash"]);
}

TEST(Annotate, ShapesDeterminismSegmentMeansAndFiles) {
  WlamDataset ds = SyntheticDataset(0);
  nn::ParameterArena arena(5);
  wlam::WlamModel model(arena, TinyOptions().model);
  const WlamEpisode& ep = ds.episodes()[1];  // human: head camera only
  EpisodeAnnotation a = AnnotateEpisode(model, ds, ep, 30, 7);
  EXPECT_EQ(a.transitions, 23);
  EXPECT_EQ(a.z_bar.size(), 23u * 32);
  EXPECT_EQ(a.g.size(), 23u * 32);
  EXPECT_EQ(a.c_seg.size(), 23u * 32);
  EpisodeAnnotation again = AnnotateEpisode(model, ds, ep, 30, 7);
  // To 1e-5, not bitwise: with more than one OpenMP thread two passes can differ in
  // the last bits (see WlamModel.OutputShapesAndDeterminism).
  auto max_diff = [](const std::vector<float>& x, const std::vector<float>& y) {
    EXPECT_EQ(x.size(), y.size());
    float m = 0;
    for (size_t i = 0; i < x.size() && i < y.size(); ++i) m = std::fmax(m, std::fabs(x[i] - y[i]));
    return m;
  };
  EXPECT_LT(max_diff(again.z_bar, a.z_bar), 1e-5f);
  EXPECT_LT(max_diff(again.g, a.g), 1e-5f);
  // The batch split does not change what a transition gets (beyond round-off).
  EpisodeAnnotation one = AnnotateEpisode(model, ds, ep, 30, 23);
  for (size_t i = 0; i < a.z_bar.size(); ++i) ASSERT_NEAR(one.z_bar[i], a.z_bar[i], 1e-4);
  // With 23 transitions and T = 30, c_seg[0] is the mean of every g.
  for (int j = 0; j < 32; ++j) {
    double mean = 0;
    for (int t = 0; t < 23; ++t) mean += a.g[t * 32 + j];
    EXPECT_NEAR(a.c_seg[j], mean / 23, 1e-5);
  }
  EXPECT_EQ(SegmentMeans({1, 2, 3, 4}, 4, 1, 2), (std::vector<float>{1.5f, 2.5f, 3.5f, 4.0f}));
  EXPECT_EQ(SegmentMeans({1, 10, 2, 20, 3, 30}, 3, 2, 3),
            (std::vector<float>{2, 20, 2.5f, 25, 3, 30}));

  ScratchDir dir("wlam-anno");
  ASSERT_TRUE(WriteAnnotation(dir.File("a.wlam"), a).ok());
  Expected<EpisodeAnnotation> back = ReadAnnotation(dir.File("a.wlam"));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->z_bar, a.z_bar);
  EXPECT_EQ(back->c_seg, a.c_seg);
  EXPECT_EQ(back->feature_dim, 32);
  EXPECT_EQ(back->episode, ep.path);
  std::filesystem::resize_file(dir.File("a.wlam"),
                               std::filesystem::file_size(dir.File("a.wlam")) - 5);
  Expected<EpisodeAnnotation> cut = ReadAnnotation(dir.File("a.wlam"));
  EXPECT_EQ(cut.status().code(), Code::kCorruption);
}

// Validation folds are by episode: features that only identify their episode (and
// targets that are one constant per episode) fit held-out rows of a seen episode
// perfectly but say nothing about a new one, so the largest penalty must win; a
// row-level split would choose the smallest.
TEST(Probe, SelectRidgeValidatesOnHeldOutEpisodesNotRows) {
  tensor::Rng rng(3);
  auto make = [&](int episodes, int first, ProbeSet* s) {
    s->dim = 16;
    s->target_dim = 1;
    for (int e = 0; e < episodes; ++e) {
      float id[16];
      for (float& v : id) v = rng.Normal();
      const float target = rng.Normal();
      for (int t = 0; t < 30; ++t) {
        for (float v : id) s->x.push_back(v + 0.01f * rng.Normal());
        s->target.push_back(target);
        s->group.push_back(first + e);
      }
    }
  };
  ProbeSet train, test;
  make(24, 0, &train);
  make(8, 100, &test);
  const std::vector<double> grid = DefaultRidgeGrid();
  EXPECT_EQ(SelectRidge(train, grid, 3), grid.back());
  EXPECT_LT(RidgeRegressionMse(train, test, grid.back()), 1.1 * MeanPredictorMse(train, test));
  EXPECT_GT(RidgeRegressionMse(train, test, grid.front()), 1.1 * MeanPredictorMse(train, test));
}

TEST(Probe, SelectRidgeKeepsASmallPenaltyForAnInformativeFeature) {
  tensor::Rng rng(4);
  ProbeSet train;
  train.dim = 4;
  train.target_dim = 1;
  for (int i = 0; i < 600; ++i) {
    float x[4];
    for (float& v : x) v = rng.Normal();
    train.x.insert(train.x.end(), x, x + 4);
    train.target.push_back(x[0] - x[2] + 0.01f * rng.Normal());
    train.group.push_back(i / 20);
  }
  EXPECT_LE(SelectRidge(train, DefaultRidgeGrid(), 3), 1e-2);
  // One episode: nothing to validate on, so the most conservative penalty.
  train.group.assign(train.size(), 7);
  EXPECT_EQ(SelectRidge(train, DefaultRidgeGrid(), 3), DefaultRidgeGrid().back());
}

TEST(Probe, LinearProbeRidgeAndBaselinesOnSyntheticFeatures) {
  tensor::Rng rng(2);
  auto make = [&](int n, ProbeSet* s) {
    s->dim = 4;
    s->target_dim = 2;
    for (int i = 0; i < n; ++i) {
      const int label = i % 3;
      float x[4];
      for (float& v : x) v = 0.3f * rng.Normal();
      x[label] += 2.0f;  // classes separable along their own axis
      s->x.insert(s->x.end(), x, x + 4);
      s->label.push_back(label);
      s->target.push_back(x[0] - 2 * x[3]);
      s->target.push_back(0.5f * x[1]);
    }
  };
  ProbeSet train, test;
  make(300, &train);
  make(150, &test);
  EXPECT_GT(LinearProbeAccuracy(train, test, {0, 1, 2}, {}), 0.95);
  EXPECT_NEAR(MajorityAccuracy(train, test, {0, 1, 2}), 1.0 / 3, 1e-9);
  EXPECT_LT(RidgeRegressionMse(train, test, 1e-4), 0.01);
  EXPECT_NEAR(MeanPredictorMse(train, test), 1.0, 0.3);
  // Only shared classes count: restricting to {1, 2} leaves a two-class problem.
  EXPECT_GT(LinearProbeAccuracy(train, test, {1, 2}, {}), 0.95);
  EXPECT_NEAR(MajorityAccuracy(train, test, {1, 2}), 0.5, 1e-9);
}

TEST(Probe, PcaKeepsTheDirectionsOfLargestVarianceAndOnlyThose) {
  // 5-D rows: dim 3 varies most (sd 4), then dim 0 (sd 2); the rest barely (sd 0.1).
  tensor::Rng rng(5);
  ProbeSet a, b;
  for (ProbeSet* s : {&a, &b}) {
    s->dim = 5;
    for (int i = 0; i < 400; ++i) {
      const float row[5] = {10 + 2 * rng.Normal(), 0.1f * rng.Normal(), 0.1f * rng.Normal(),
                            -3 + 4 * rng.Normal(), 0.1f * rng.Normal()};
      s->x.insert(s->x.end(), row, row + 5);
      s->label.push_back(i % 2);
      s->group.push_back(i / 50);
    }
  }
  const PcaMap m = FitPca({&a, &b}, 2);
  ASSERT_EQ(m.width, 2);
  EXPECT_NEAR(m.mean[0], 10.0, 0.3);
  EXPECT_NEAR(m.mean[3], -3.0, 0.5);
  // Column 0 is +-e3, column 1 is +-e0.
  EXPECT_NEAR(std::abs(m.basis[3 * 2 + 0]), 1.0, 1e-3);
  EXPECT_NEAR(std::abs(m.basis[0 * 2 + 1]), 1.0, 1e-3);
  const ProbeSet p = Project(a, m);
  ASSERT_EQ(p.dim, 2);
  ASSERT_EQ(p.x.size(), 800u);
  EXPECT_EQ(p.label, a.label);  // labels and groups travel unchanged
  EXPECT_EQ(p.group, a.group);
  double var0 = 0, var1 = 0;
  for (size_t i = 0; i < 400; ++i)
    var0 += p.x[2 * i] * p.x[2 * i], var1 += p.x[2 * i + 1] * p.x[2 * i + 1];
  EXPECT_NEAR(std::sqrt(var0 / 400), 4.0, 0.4);
  EXPECT_NEAR(std::sqrt(var1 / 400), 2.0, 0.2);
  // A width beyond the feature's keeps every direction (a rotation).
  EXPECT_EQ(FitPca({&a}, 8).width, 5);
}

}  // namespace
}  // namespace wla3::stages
