#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <thread>

#include "wla3/collective/transport/inproc.h"
#include "wla3/data/episode.h"
#include "wla3/models/gpm/data.h"
#include "wla3/models/gpm/gpm.h"
#include "wla3/models/gpm/inference.h"
#include "wla3/models/gpm/tokenizer.h"
#include "wla3/nn/checkpoint.h"
#include "wla3/stages/annotate_stage.h"
#include "wla3/stages/gpm_dataset.h"
#include "wla3/stages/open_loop_eval.h"
#include "wla3/stages/stage.h"
#include "wla3/stages/training_loop.h"
#include "wla3/tensor/rng.h"

namespace wla3::models::gpm {
namespace {

using tensor::Tensor;

const std::vector<std::string> kInstructions = {"place the eraser on the shelf",
                                                "move the book to the bookshelf"};

GpmOptions Tiny(Variant v, Phase p) {
  GpmOptions o = GpmOptions::Preset("tiny").value();
  o.variant = v;
  o.phase = p;
  o.image_size = 16;
  o.dim = 32;
  o.expert_dim = 32;
  o.vlm_layers = 1;
  o.expert_layers = 1;
  o.max_words = 8;
  o.sla_dim = 8;
  o.vocabulary = Tokenizer::Build(kInstructions).Serialize();
  o.world_model.image_size = 16;
  o.world_model.dim = 32;
  o.world_model.layers = 1;
  o.world_model.feature_dim = 8;
  o.world_model.horizon = 2;
  o.world_model.max_words = 8;
  o.world_model.vocabulary = o.vocabulary;
  return o;
}

// An in-memory episode; `with_everything` fills state and actions even for human (to
// show the mixture ignores them).
PolicyEpisode MakeEpisode(const std::string& embodiment, int steps, uint64_t seed, int sla_dim) {
  PolicyEpisode ep;
  ep.embodiment = embodiment;
  ep.instruction = kInstructions[seed % 2];
  ep.steps = steps;
  ep.image_size = 16;
  ep.seed = static_cast<int64_t>(seed);
  tensor::Rng rng(seed);
  const int cams = embodiment == "agibot_g1" ? 3 : 1;
  for (int s = 0; s < cams; ++s) {
    ep.images[static_cast<size_t>(embodiment == "umi_gripper" ? 1 : s)].resize(
        static_cast<size_t>(steps) * 16 * 16 * 3);
    for (uint8_t& v : ep.images[static_cast<size_t>(embodiment == "umi_gripper" ? 1 : s)]) {
      v = static_cast<uint8_t>(rng.NextU64() & 0xff);
    }
  }
  const int d = embodiment == "umi_gripper" ? 8 : 16;
  ep.state.resize(static_cast<size_t>(steps * d));
  for (float& v : ep.state) v = rng.Normal();
  ep.actions.resize(static_cast<size_t>(steps * d));
  for (float& v : ep.actions) v = rng.Normal();
  ep.action_steps = steps;
  ep.transitions = steps - 1;
  ep.sla_dim = sla_dim;
  ep.latents.resize(static_cast<size_t>(ep.transitions * kLatentDim));
  for (float& v : ep.latents) v = rng.Normal();
  ep.c_seg.resize(static_cast<size_t>(ep.transitions * sla_dim));
  for (float& v : ep.c_seg) v = rng.Normal();
  return ep;
}

TEST(GpmOptions, ConfigRoundTripsAndNamesTheKind) {
  for (Variant v : {Variant::kBaseline, Variant::kLacwm, Variant::kLara, Variant::kFull}) {
    for (Phase p : {Phase::kMid, Phase::kPost}) {
      GpmOptions o = Tiny(v, p);
      ASSERT_TRUE(o.Validate().ok()) << o.Validate().ToString();
      Expected<GpmOptions> back = GpmOptions::FromConfigString(o.ConfigString());
      ASSERT_TRUE(back.ok()) << back.status().ToString();
      EXPECT_EQ(o.ConfigString(), back->ConfigString());
      EXPECT_EQ(PhaseName(p), o.ConfigString().substr(0, PhaseName(p).size()));
    }
  }
  EXPECT_EQ(32, Tiny(Variant::kLacwm, Phase::kMid).chunk_width());
  EXPECT_EQ(64, Tiny(Variant::kLara, Phase::kMid).chunk_width());
  EXPECT_TRUE(Tiny(Variant::kFull, Phase::kMid).HasSemantic());
  EXPECT_FALSE(Tiny(Variant::kFull, Phase::kPost).HasSemantic());
  EXPECT_FALSE(Tiny(Variant::kLara, Phase::kMid).HasSemantic());
}

TEST(Tokenizer, MapsUnknownWordsToTheUnknownTokenAndPads) {
  Tokenizer t = Tokenizer::Build(kInstructions);
  std::vector<int64_t> ids = t.Encode("Place the STAPLER on the shelf.", 8);
  ASSERT_EQ(8u, ids.size());
  EXPECT_NE(Tokenizer::kUnknownId, ids[0]);
  EXPECT_EQ(Tokenizer::kUnknownId, ids[2]);
  EXPECT_EQ(ids[1], ids[4]);  // "the"
  EXPECT_EQ(Tokenizer::kPadId, ids[6]);
  EXPECT_EQ(Tokenizer::Parse(t.Serialize()).value().Serialize(), t.Serialize());
}

// Masked branch sums against a plain loop, including a batch where the robot branch has
// no targets at all (two human samples).
TEST(GpmLosses, MaskedBranchSumsMatchHandComputedValues) {
  GpmOptions o = Tiny(Variant::kFull, Phase::kMid);
  nn::ParameterArena arena(1);
  GpmModel model(arena, o);
  Tokenizer tok = Tokenizer::Parse(o.vocabulary).value();
  for (bool human_only : {false, true}) {
    std::vector<PolicyEpisode> eps = {
        MakeEpisode(human_only ? "human_hand" : "agibot_g1", 20, 1, 8),
        MakeEpisode("human_hand", 12, 2, 8)};
    const int64_t n = 2;
    GpmBatch b(o, n);
    FillGpmSample(model, tok, eps[0], 5, 11, &b, 0);
    FillGpmSample(model, tok, eps[1], 0, 12, &b, 1);
    std::vector<float> hat(static_cast<size_t>(n * kChunkSteps * 64)), star(hat.size());
    for (size_t i = 0; i < hat.size(); ++i) {
      hat[i] = std::sin(0.3f * float(i));
      star[i] = 0.5f * std::cos(0.7f * float(i));
    }
    std::vector<float> c_hat(static_cast<size_t>(n * o.sla_dim));
    for (size_t i = 0; i < c_hat.size(); ++i) c_hat[i] = 0.1f * float(i);
    GpmForward f{Tensor::FromVector({n, kChunkSteps, 64}, hat),
                 Tensor::FromVector({n, kChunkSteps, 64}, star),
                 Tensor::FromVector({n, o.sla_dim}, c_hat), Tensor()};
    GpmLossSums l = GpmLosses(o, b, f);
    double lat = 0, lat_count = 0, rob = 0, rob_count = 0, sem = 0, sem_count = 0;
    for (int64_t i = 0; i < n; ++i) {
      for (int k = 0; k < kChunkSteps; ++k) {
        for (int j = 0; j < 64; ++j) {
          const size_t x = static_cast<size_t>((i * kChunkSteps + k) * 64 + j);
          const double d2 = double(hat[x] - star[x]) * (hat[x] - star[x]);
          const float m =
              j < 32 ? b.latent_mask[static_cast<size_t>(i * kChunkSteps + k)]
                     : b.action_mask[static_cast<size_t>((i * kChunkSteps + k) * 32 + j - 32)];
          (j < 32 ? lat : rob) += m * d2;
          (j < 32 ? lat_count : rob_count) += m;
        }
      }
      if (b.sla_mask[static_cast<size_t>(i)] > 0) {
        sem_count += 1;
        for (int64_t j = 0; j < o.sla_dim; ++j) {
          const double d = c_hat[static_cast<size_t>(i * o.sla_dim + j)] -
                           b.c_seg[static_cast<size_t>(i * o.sla_dim + j)];
          sem += d * d;
        }
      }
    }
    // Latent targets: sample 0 has 19 - 5 = 14 transitions left in the chunk, sample 1 has 11.
    EXPECT_EQ(32.0 * (14 + 11), lat_count);
    EXPECT_EQ(human_only ? 0.0 : 16.0 * 15, rob_count);  // steps 5..19 of 20, 16 coordinates
    EXPECT_EQ(lat_count, l.branch[kBranchLatent].count);
    EXPECT_EQ(rob_count, l.branch[kBranchRobot].count);
    EXPECT_EQ(2.0, sem_count);
    EXPECT_EQ(sem_count, l.branch[kBranchSemantic].count);
    EXPECT_NEAR(lat, l.branch[kBranchLatent].numerator.item(), 1e-4 * lat);
    EXPECT_NEAR(rob, l.branch[kBranchRobot].numerator.item(), 1e-4 * rob + 1e-9);
    EXPECT_NEAR(sem, l.branch[kBranchSemantic].numerator.item(), 1e-4 * sem);
    if (human_only) {
      EXPECT_EQ(0.0f, l.branch[kBranchRobot].numerator.item());
    }
  }
}

TEST(GpmData, HumanSamplesNeverFeedTheRobotBranchAndHaveZeroState) {
  GpmOptions o = Tiny(Variant::kFull, Phase::kMid);
  nn::ParameterArena arena(2);
  GpmModel model(arena, o);
  Tokenizer tok = Tokenizer::Parse(o.vocabulary).value();
  // A human episode whose arrays (wrongly) hold state and actions: the mixture ignores them.
  PolicyEpisode human = MakeEpisode("human_hand", 40, 3, 8);
  PolicyEpisode robot = MakeEpisode("agibot_g1", 40, 4, 8);
  GpmBatch b(o, 2);
  FillGpmSample(model, tok, robot, 3, 1, &b, 0);
  FillGpmSample(model, tok, human, 3, 2, &b, 1);
  for (int j = 0; j < kPolicyStateDim; ++j) EXPECT_EQ(0.0f, b.state[static_cast<size_t>(32 + j)]);
  double human_rob = 0, human_lat = 0;
  for (int k = 0; k < kChunkSteps; ++k) {
    human_lat += b.latent_mask[static_cast<size_t>(kChunkSteps + k)];
    for (int j = 0; j < kActionDim; ++j)
      human_rob += b.action_mask[static_cast<size_t>((kChunkSteps + k) * 32 + j)];
  }
  EXPECT_EQ(0.0, human_rob);
  EXPECT_EQ(30.0, human_lat);
  // The robot branch of [robot, human] equals that of [robot] alone, whatever the human
  // sample's velocities are; the latent branch sees both.
  tensor::NoGradGuard no_grad;
  GpmForward f = model.Forward(b);
  GpmLossSums both = GpmLosses(o, b, f);
  GpmBatch one(o, 1);
  FillGpmSample(model, tok, robot, 3, 1, &one, 0);
  GpmLossSums alone = GpmLosses(o, one, model.Forward(one));
  EXPECT_EQ(alone.branch[kBranchRobot].count, both.branch[kBranchRobot].count);
  EXPECT_NEAR(alone.branch[kBranchRobot].numerator.item(),
              both.branch[kBranchRobot].numerator.item(),
              1e-4 * alone.branch[kBranchRobot].numerator.item());
  EXPECT_GT(both.branch[kBranchLatent].count, alone.branch[kBranchLatent].count);
  // Valid coordinates: 16 for g1, 8 for UMI.
  PolicyEpisode umi = MakeEpisode("umi_gripper", 40, 5, 8);
  FillGpmSample(model, tok, umi, 0, 3, &one, 0);
  for (int j = 0; j < kActionDim; ++j)
    EXPECT_EQ(j < 8 ? 1.0f : 0.0f, one.action_mask[static_cast<size_t>(j)]);
  EXPECT_EQ(8, NativeActionDim("umi_gripper"));
  EXPECT_EQ(16, NativeActionDim("agibot_g1"));
  EXPECT_EQ(0, NativeActionDim("human_hand"));
}

TEST(GpmModel, SlaTargetsAndPredictionsHaveTheSegmentFeatureShape) {
  GpmOptions o = Tiny(Variant::kFull, Phase::kMid);
  nn::ParameterArena arena(3);
  GpmModel model(arena, o);
  Tokenizer tok = Tokenizer::Parse(o.vocabulary).value();
  PolicyEpisode ep = MakeEpisode("agibot_g1", 10, 6, 8);
  GpmBatch b(o, 3);
  FillGpmSample(model, tok, ep, 2, 1, &b, 0);
  FillGpmSample(model, tok, ep, 8, 1, &b, 1);
  FillGpmSample(model, tok, ep, 9, 1, &b, 2);  // past the last transition: no target
  EXPECT_EQ(size_t(3 * 8), b.c_seg.size());
  for (int j = 0; j < 8; ++j)
    EXPECT_EQ(ep.c_seg[static_cast<size_t>(2 * 8 + j)], b.c_seg[static_cast<size_t>(j)]);
  EXPECT_EQ(1.0f, b.sla_mask[0]);
  EXPECT_EQ(1.0f, b.sla_mask[1]);
  EXPECT_EQ(0.0f, b.sla_mask[2]);
  tensor::NoGradGuard no_grad;
  GpmForward f = model.Forward(b);
  ASSERT_TRUE(f.c_hat.defined());
  EXPECT_EQ(3, f.c_hat.dim(0));
  EXPECT_EQ(8, f.c_hat.dim(1));
  EXPECT_EQ(30, f.v_hat.dim(1));
  EXPECT_EQ(64, f.v_hat.dim(2));
  // Post-training has no semantic query, head or loss.
  nn::ParameterArena post_arena(3);
  GpmModel post(post_arena, Tiny(Variant::kFull, Phase::kPost));
  EXPECT_EQ(-1, post_arena.Find("gpm.sem.query"));
  EXPECT_EQ(-1, post_arena.Find("gpm.sem.head.weight"));
  EXPECT_FALSE(post.Forward(b).c_hat.defined());
  EXPECT_FALSE(
      GpmLosses(post.options(), b, post.Forward(b)).branch[kBranchSemantic].numerator.defined());
  // LAC-WM is frozen inside the policy.
  EXPECT_TRUE(arena.info(arena.Find("lacwm.head.weight")).frozen);
  EXPECT_FALSE(arena.info(arena.Find("gpm.wm.proj.weight")).frozen);
}

// The flow path of the expert's objective against values computed here from the batch:
// the target X = [z_bar ; a] (full variant), X_tau = (1 - tau) eps + tau X and
// V* = X - eps. At tau = 0 the expert sees the noise itself, so Forward's prediction is
// the first Euler step of one-step sampling from that noise (X_1 = eps + v(eps, 0));
// a path with tau and 1 - tau swapped would show it the target instead, and fails.
TEST(GpmModel, FlowPathRunsFromNoiseAtTauZeroAndTargetsTheChunkMinusTheNoise) {
  GpmOptions o = Tiny(Variant::kFull, Phase::kMid);
  nn::ParameterArena arena(11);
  GpmModel model(arena, o);
  Tokenizer tok = Tokenizer::Parse(o.vocabulary).value();
  PolicyEpisode ep = MakeEpisode("agibot_g1", 10, 9, 8);
  GpmBatch b(o, 2);
  FillGpmSample(model, tok, ep, 1, 1, &b, 0);
  FillGpmSample(model, tok, ep, 5, 2, &b, 1);
  const int W = static_cast<int>(o.chunk_width());
  ASSERT_EQ(kLatentDim + kActionDim, W);
  tensor::NoGradGuard no_grad;
  const std::vector<float> v_star = model.Forward(b).v_star.ToVector();
  ASSERT_EQ(size_t(2 * 30 * W), v_star.size());
  float worst = 0;
  for (int n = 0; n < 2; ++n) {
    for (int t = 0; t < 30; ++t) {
      for (int j = 0; j < W; ++j) {
        const size_t row = size_t(n * 30 + t);
        const float target = j < kLatentDim ? b.latents[row * kLatentDim + size_t(j)]
                                            : b.actions[row * kActionDim + size_t(j - kLatentDim)];
        const size_t i = row * size_t(W) + size_t(j);
        worst = std::max(worst, std::fabs(v_star[i] - (target - b.noise[i])));
      }
    }
  }
  EXPECT_LT(worst, 1e-6f);

  b.tau = {0.0f, 0.0f};
  const std::vector<float> v0 = model.Forward(b).v_hat.ToVector();
  const std::vector<float> x1 = model.SampleReference(b, 1).ToVector();
  ASSERT_EQ(v0.size(), x1.size());
  float step_error = 0, target_gap = 0;
  for (size_t i = 0; i < v0.size(); ++i) {
    step_error = std::max(step_error, std::fabs(x1[i] - b.noise[i] - v0[i]));
    target_gap = std::max(target_gap, std::fabs(v_star[i]));
  }
  EXPECT_LT(step_error, 1e-5f);
  ASSERT_GT(target_gap, 1e-2f);  // noise and target differ, so the check can tell them apart
  // The same comparison with the target in place of the noise fails.
  GpmBatch at_target = b;
  for (size_t i = 0; i < v_star.size(); ++i) at_target.noise[i] = b.noise[i] + v_star[i];
  const std::vector<float> x1_target = model.SampleReference(at_target, 1).ToVector();
  float swapped_error = 0;
  for (size_t i = 0; i < v0.size(); ++i)
    swapped_error = std::max(swapped_error, std::fabs(x1_target[i] - at_target.noise[i] - v0[i]));
  EXPECT_GT(swapped_error, 1e-3f);
}

// The convolutional stem adds one token per camera slot: its parameters learn from the
// frames, sampling through the cached expert plan still agrees with the reference, and
// an absent camera's keypoint token is blocked like its patches.
TEST(GpmModel, KeypointStemAddsOneTokenPerCameraThatLearnsFromTheFrames) {
  GpmOptions o = Tiny(Variant::kBaseline, Phase::kMid);
  EXPECT_EQ(std::string::npos, o.ConfigString().find("keypoints"));
  o.keypoints = 4;
  ASSERT_TRUE(o.Validate().ok()) << o.Validate().ToString();
  EXPECT_EQ(3 * (4 + 1), o.camera_tokens());
  Expected<GpmOptions> back = GpmOptions::FromConfigString(o.ConfigString());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(4, back->keypoints);
  GpmOptions bad = o;
  bad.keypoints = 65;
  EXPECT_FALSE(bad.Validate().ok());
  // Frames and patches twice the size and a strided stem: the tokens of the original.
  GpmOptions wide = o;
  wide.image_size = 2 * o.image_size;
  wide.patch = 2 * o.patch;
  wide.stem_stride = 2;
  ASSERT_TRUE(wide.Validate().ok()) << wide.Validate().ToString();
  EXPECT_EQ(o.camera_tokens(), wide.camera_tokens());
  Expected<GpmOptions> wide_back = GpmOptions::FromConfigString(wide.ConfigString());
  ASSERT_TRUE(wide_back.ok()) << wide_back.status().ToString();
  EXPECT_EQ(2, wide_back->stem_stride);
  EXPECT_EQ(2 * o.patch, wide_back->patch);
  EXPECT_EQ(std::string::npos, o.ConfigString().find("stem_stride"));  // old configs stay
  bad = wide;
  bad.stem_stride = 3;
  EXPECT_FALSE(bad.Validate().ok());

  nn::ParameterArena arena(5);
  GpmModel model(arena, o);
  for (const char* name : {"gpm.vlm.keypoints.0.conv.0.weight", "gpm.vlm.keypoints.2.score.weight",
                           "gpm.vlm.keypoints.1.token.weight"}) {
    EXPECT_GE(arena.Find(name), 0) << name;
  }
  Tokenizer tok = Tokenizer::Parse(o.vocabulary).value();
  PolicyEpisode robot = MakeEpisode("agibot_g1", 10, 7, 8);
  PolicyEpisode umi = MakeEpisode("umi_gripper", 10, 8, 8);  // hand_left camera only
  GpmBatch b(o, 2);
  FillGpmSample(model, tok, robot, 3, 1, &b, 0);
  FillGpmSample(model, tok, umi, 3, 2, &b, 1);
  ASSERT_EQ(0.0f, b.camera_present[1 * kNumCameraSlots + 0]);

  arena.ZeroGrad();
  {
    tensor::Tape tape;
    GpmLossSums l = GpmLosses(o, b, model.Forward(b));
    tape.Backward(l.branch[kBranchRobot].numerator);
  }
  const nn::ParamInfo& stem = arena.info(arena.Find("gpm.vlm.keypoints.0.conv.0.weight"));
  double grad = 0;
  for (size_t i = 0; i < stem.size; ++i) grad += std::fabs(arena.grads()[stem.offset + i]);
  EXPECT_GT(grad, 0.0) << "no gradient reaches the head camera's stem";

  const std::vector<float> planned = model.Sample(b, 3).ToVector();
  const std::vector<float> reference = model.SampleReference(b, 3).ToVector();
  ASSERT_EQ(planned.size(), reference.size());
  for (size_t i = 0; i < planned.size(); ++i) ASSERT_NEAR(planned[i], reference[i], 1e-4f) << i;

  // The UMI sample (row 1) has no head camera: what its head frame holds does not matter
  // beyond round-off, while the robot's (row 0) does.
  const size_t frame = 3 * 16 * 16, row = 30 * 32;
  auto max_change = [&](size_t first_pixel, size_t first_value) {
    GpmBatch changed = b;
    for (size_t i = first_pixel; i < first_pixel + frame; ++i) changed.images[0][i] = 1.0f;
    tensor::NoGradGuard no_grad;
    const std::vector<float> v0 = model.Forward(b).v_hat.ToVector();
    const std::vector<float> v1 = model.Forward(changed).v_hat.ToVector();
    float most = 0;
    for (size_t i = first_value; i < first_value + row; ++i)
      most = std::max(most, std::fabs(v0[i] - v1[i]));
    return most;
  };
  EXPECT_LT(max_change(frame, row), 1e-5f);
  EXPECT_GT(max_change(0, 0), 1e-3f);
}

// locate_object: an auxiliary regression of the object's position that trains the visual
// path and that the policy never reads.
TEST(GpmModel, LocateObjectRegressesTheObjectFromTheHeadKeypointTokenOnly) {
  GpmOptions o = Tiny(Variant::kBaseline, Phase::kMid);
  o.locate_object = true;
  EXPECT_FALSE(o.Validate().ok());  // it reads the keypoint token: no stem, no head
  o.keypoints = 4;
  ASSERT_TRUE(o.Validate().ok()) << o.Validate().ToString();
  Expected<GpmOptions> back = GpmOptions::FromConfigString(o.ConfigString());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(back->locate_object);
  GpmOptions off = o;
  off.locate_object = false;
  EXPECT_EQ(std::string::npos, off.ConfigString().find("locate_object"));  // old configs stay

  nn::ParameterArena arena(6);
  GpmModel model(arena, o);
  ASSERT_GE(arena.Find("gpm.locate.head.weight"), 0);
  ASSERT_GE(arena.Find("gpm.norm.object_mean"), 0);
  {
    nn::ParameterArena plain_arena(6);
    GpmModel plain(plain_arena, off);
    EXPECT_LT(plain_arena.Find("gpm.locate.head.weight"), 0);
    EXPECT_LT(plain_arena.Find("gpm.norm.object_mean"), 0);
  }
  PolicyEpisode seen = MakeEpisode("agibot_g1", 10, 7, 8);
  for (int t = 0; t < seen.steps; ++t)
    seen.object_position.insert(seen.object_position.end(), {0.4f + 0.01f * t, -0.1f, 0.8f});
  const PolicyEpisode unseen = MakeEpisode("agibot_g1", 10, 9, 8);  // recorded without it
  SetStatistics({seen, unseen}, &model);
  EXPECT_NEAR(model.object_mean()[0], 0.445f, 1e-5f);  // over the steps that have it
  EXPECT_NEAR(model.object_mean()[2], 0.8f, 1e-5f);
  EXPECT_NEAR(model.object_std()[0], 0.01f * std::sqrt(8.25f), 1e-5f);
  EXPECT_FLOAT_EQ(model.object_std()[1], 1e-3f);  // a constant coordinate: the floor

  Tokenizer tok = Tokenizer::Parse(o.vocabulary).value();
  GpmBatch b(o, 2);
  FillGpmSample(model, tok, seen, 9, 1, &b, 0);
  FillGpmSample(model, tok, unseen, 3, 2, &b, 1);
  EXPECT_EQ(1.0f, b.object_mask[0]);
  EXPECT_EQ(0.0f, b.object_mask[1]);
  EXPECT_NEAR(b.object_position[0], (0.49f - 0.445f) / model.object_std()[0], 1e-4f);
  {
    // locate_at_rest: only the steps where the object is still within 1 cm of where the
    // episode found it (here it moves 1 cm per step). It needs locate_object.
    GpmOptions rest = o;
    rest.locate_at_rest = true;
    ASSERT_TRUE(rest.Validate().ok()) << rest.Validate().ToString();
    EXPECT_TRUE(GpmOptions::FromConfigString(rest.ConfigString())->locate_at_rest);
    nn::ParameterArena rest_arena(6);
    GpmModel rest_model(rest_arena, rest);
    SetStatistics({seen}, &rest_model);
    GpmBatch rb(rest, 2);
    FillGpmSample(rest_model, tok, seen, 0, 1, &rb, 0);
    FillGpmSample(rest_model, tok, seen, 2, 1, &rb, 1);
    EXPECT_EQ(1.0f, rb.object_mask[0]);
    EXPECT_EQ(0.0f, rb.object_mask[1]);
    rest.locate_object = false;
    EXPECT_FALSE(rest.Validate().ok());
  }

  // The open-loop evaluation scores the head in metres beside the training mean's error:
  // steps 0 and 5 sit 4.5 and 0.5 cm from the mean along x.
  const stages::OpenLoopEvaluation ev =
      stages::EvaluateOpenLoop(model, {seen, unseen}, {}, {.stride = 5, .flow_steps = 1});
  EXPECT_NEAR(ev.object_rmse_m_mean, std::sqrt((0.045 * 0.045 + 0.005 * 0.005) / 2), 1e-5);
  EXPECT_TRUE(std::isfinite(ev.object_rmse_m));
  EXPECT_GT(ev.object_rmse_m, 0.0);
  // The start-of-episode figures take step 0 alone.
  EXPECT_NEAR(ev.object_rmse_m_start_mean, 0.045, 1e-5);
  EXPECT_TRUE(std::isfinite(ev.object_rmse_m_start));
  EXPECT_GT(ev.object_rmse_m_start, 0.0);
  {
    nn::ParameterArena plain_arena(6);
    GpmModel plain(plain_arena, off);
    SetStatistics({seen}, &plain);
    EXPECT_TRUE(std::isnan(
        stages::EvaluateOpenLoop(plain, {seen}, {}, {.stride = 5, .flow_steps = 1}).object_rmse_m));
  }

  arena.ZeroGrad();
  GpmForward f;
  GpmLossSums l;
  {
    tensor::Tape tape;
    f = model.Forward(b);
    l = GpmLosses(o, b, f);
    ASSERT_TRUE(l.branch[kBranchObject].numerator.defined());
    tape.Backward(l.branch[kBranchObject].numerator);
  }
  EXPECT_EQ(3.0, l.branch[kBranchObject].count);  // the one sample that has a target
  const std::vector<float> hat = f.object_hat.ToVector();
  ASSERT_EQ(6u, hat.size());
  double want = 0;
  for (int j = 0; j < 3; ++j) want += std::pow(hat[j] - b.object_position[j], 2);
  EXPECT_NEAR(want, l.branch[kBranchObject].numerator.item(), 1e-4 * (1 + want));
  auto grad_of = [&](const char* name) {
    const nn::ParamInfo& p = arena.info(arena.Find(name));
    double g = 0;
    for (size_t i = 0; i < p.size; ++i) g += std::fabs(arena.grads()[p.offset + i]);
    return g;
  };
  EXPECT_GT(grad_of("gpm.vlm.keypoints.0.conv.0.weight"), 0.0) << "the head camera's stem";
  EXPECT_GT(grad_of("gpm.locate.head.weight"), 0.0);
  EXPECT_EQ(grad_of("gpm.expert.out.weight"), 0.0) << "the action expert is not the target";

  // The chunk does not depend on the head's weights.
  tensor::NoGradGuard no_grad;
  const std::vector<float> before = model.Forward(b).v_hat.ToVector();
  const nn::ParamInfo& head = arena.info(arena.Find("gpm.locate.head.weight"));
  for (size_t i = 0; i < head.size; ++i) arena.data()[head.offset + i] += 0.1f * float(i % 7);
  const std::vector<float> after = model.Forward(b).v_hat.ToVector();
  ASSERT_EQ(before.size(), after.size());
  for (size_t i = 0; i < before.size(); ++i) ASSERT_NEAR(before[i], after[i], 1e-5f) << i;
  const std::vector<float> moved = model.Forward(b).object_hat.ToVector();
  double change = 0;
  for (size_t i = 0; i < hat.size(); ++i) change += std::fabs(moved[i] - hat[i]);
  EXPECT_GT(change, 0.1);
}

// The loop reduces the model's counts and numerators; its branch losses and EMA must
// follow the appendix equations from those global values, the same on 1 and 2 workers.
TEST(GpmTraining, EmaFollowsGlobalBranchLossesAndIsIdenticalAcrossRanks) {
  GpmOptions o = Tiny(Variant::kFull, Phase::kMid);
  // Human-only data: the robot branch never has a target.
  std::vector<PolicyEpisode> eps = {MakeEpisode("human_hand", 20, 7, 8),
                                    MakeEpisode("human_hand", 24, 8, 8)};
  const float rho = 0.6f;
  auto run = [&](int world) {
    collective::InprocHub hub;
    std::vector<std::vector<stages::StepReport>> reports(static_cast<size_t>(world));
    std::vector<float> first_counts(kNumBranches), first_numerators(kNumBranches);
    std::vector<std::thread> threads;
    for (int r = 0; r < world; ++r) {
      threads.emplace_back([&, r] {
        auto transport = hub.Join(77, static_cast<uint16_t>(r));
        nn::ParameterArena arena(42);
        GpmModel model(arena, o);
        SetStatistics(eps, &model);
        stages::GpmTrainModel trainer(&eps, &model, &arena, 9, 4);
        if (world == 1 && r == 0) {
          trainer.Forward(0, 0, 4, first_counts.data(), first_numerators.data());
          trainer.Backward(std::vector<float>(kNumBranches, 0.0f).data());
        }
        stages::TrainingLoopOptions lo;
        lo.steps = 3;
        lo.global_batch = 4;
        lo.ema_rho = rho;
        lo.branch_weights = {1.0f, 1.0f, 0.1f, 1.0f};
        lo.timeout_ms = 20000;
        lo.membership.initial_world = world;
        lo.membership.max_world = world;
        lo.membership.lease_ms = 2000;
        lo.form_timeout_ms = 20000;
        stages::TrainingLoop loop(&trainer, transport.get(), lo);
        auto result = loop.Run(nullptr, [&](const stages::StepReport& s) {
          reports[static_cast<size_t>(r)].push_back(s);
        });
        ASSERT_TRUE(result.ok()) << result.status().ToString();
      });
    }
    for (auto& t : threads) t.join();
    if (world == 1) {
      // Step 0: L_b = N_b / D_b of the model's own sums; the robot branch has no target.
      EXPECT_EQ(0.0f, first_counts[kBranchRobot]);
      EXPECT_FLOAT_EQ(first_numerators[0] / first_counts[0], reports[0][0].branch_loss[0]);
      EXPECT_FLOAT_EQ(first_numerators[2] / first_counts[2], reports[0][0].branch_loss[2]);
    }
    return reports;
  };
  auto one = run(1);
  ASSERT_EQ(3u, one[0].size());
  for (int b : {kBranchLatent, kBranchSemantic}) {
    float m = one[0][0].branch_loss[static_cast<size_t>(b)];  // first value m = L
    EXPECT_FLOAT_EQ(m, one[0][0].ema[static_cast<size_t>(b)]);
    for (size_t s = 1; s < 3; ++s) {
      m = rho * m + (1 - rho) * one[0][s].branch_loss[static_cast<size_t>(b)];
      EXPECT_NEAR(m, one[0][s].ema[static_cast<size_t>(b)], 1e-5f * m);
    }
  }
  for (size_t s = 0; s < 3; ++s) {
    EXPECT_TRUE(std::isnan(one[0][s].branch_loss[kBranchRobot]));
    EXPECT_EQ(0.0f, one[0][s].ema[kBranchRobot]);  // never updated
  }
  auto two = run(2);
  for (size_t s = 0; s < 3; ++s) {
    for (int b = 0; b < kNumBranches; ++b) {
      EXPECT_EQ(two[0][s].ema[static_cast<size_t>(b)], two[1][s].ema[static_cast<size_t>(b)])
          << "step " << s;
      if (b != kBranchRobot) {
        EXPECT_NEAR(one[0][s].ema[static_cast<size_t>(b)], two[0][s].ema[static_cast<size_t>(b)],
                    2e-3f * one[0][s].ema[static_cast<size_t>(b)]);
      }
    }
  }
}

std::string TempDir(const std::string& name) {
  const std::string d = (std::filesystem::temp_directory_path() /
                         ("gpm_test_" + name + "_" + std::to_string(::getpid())))
                            .string();
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

TEST(GpmPolicy, InferenceIsDeterministicAndRefusesOtherCheckpointKinds) {
  const std::string dir = TempDir("policy");
  GpmOptions o = Tiny(Variant::kFull, Phase::kPost);
  nn::ParameterArena arena(4);
  GpmModel model(arena, o);
  std::vector<PolicyEpisode> eps = {MakeEpisode("agibot_g1", 20, 9, 8)};
  SetStatistics(eps, &model);
  ASSERT_TRUE(nn::SaveCheckpoint(dir + "/gpm_post.ckpt", o.ConfigString(), arena, {}).ok());
  Expected<std::unique_ptr<GpmPolicy>> policy = GpmPolicy::Load(dir + "/gpm_post.ckpt");
  ASSERT_TRUE(policy.ok()) << policy.status().ToString();
  EXPECT_EQ("gpm_post", (*policy)->info().kind);
  EXPECT_EQ("full", (*policy)->info().variant);
  PolicyObservation obs;
  obs.embodiment = "agibot_g1";
  obs.instruction = "place the eraser on the shelf";
  obs.state.assign(16, 0.1f);
  PolicyImage im{"head", 24, 20, std::vector<uint8_t>(24 * 20 * 3)};
  for (size_t i = 0; i < im.rgb.size(); ++i) im.rgb[i] = static_cast<uint8_t>(i * 7);
  obs.images.push_back(im);
  Expected<PolicyChunk> a = (*policy)->Predict(obs, {.flow_steps = 4, .seed = 5});
  Expected<PolicyChunk> b = (*policy)->Predict(obs, {.flow_steps = 4, .seed = 5});
  Expected<PolicyChunk> c = (*policy)->Predict(obs, {.flow_steps = 4, .seed = 6});
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  // Same seed: the same chunk up to float round-off; another seed: another chunk.
  auto max_diff = [](const std::vector<float>& x, const std::vector<float>& y) {
    float m = 0;
    for (size_t i = 0; i < x.size(); ++i) m = std::max(m, std::fabs(x[i] - y[i]));
    return m;
  };
  EXPECT_LT(max_diff(a->native, b->native), 1e-4f);
  EXPECT_LT(max_diff(a->latents, b->latents), 1e-4f);
  EXPECT_GT(max_diff(a->native, c->native), 0.1f);
  EXPECT_EQ(size_t(30 * 16), a->native.size());
  EXPECT_EQ(size_t(30 * 32), a->actions.size());
  EXPECT_EQ(size_t(30 * 32), a->latents.size());
  EXPECT_EQ(16, a->action_dim);
  for (int j = 0; j < 32; ++j) {
    EXPECT_EQ(j < 16 ? 1 : 0, a->valid[static_cast<size_t>(j)]);
    EXPECT_EQ(0.0f, a->actions[static_cast<size_t>(5 * 32 + j)] * (j >= 16));
  }
  for (float v : a->native) EXPECT_TRUE(std::isfinite(v));
  // Bad input is refused.
  obs.state.resize(15);
  EXPECT_FALSE((*policy)->Predict(obs, {}).ok());
  obs.state.resize(16);
  obs.embodiment = "quadruped";
  EXPECT_FALSE((*policy)->Predict(obs, {}).ok());
  obs.embodiment = "agibot_g1";
  EXPECT_FALSE((*policy)->Predict(obs, {.flow_steps = 0}).ok());
  // A LAC-WM checkpoint is not a policy.
  nn::ParameterArena wm_arena(1);
  lacwm::LacwmModel wm(wm_arena, o.world_model);
  ASSERT_TRUE(
      nn::SaveCheckpoint(dir + "/lacwm.ckpt", o.world_model.ConfigString(), wm_arena, {}).ok());
  Expected<std::unique_ptr<GpmPolicy>> wrong = GpmPolicy::Load(dir + "/lacwm.ckpt");
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(std::string::npos, wrong.status().ToString().find("'lacwm' checkpoint"));
  EXPECT_FALSE(GpmPolicy::Load(dir + "/missing.ckpt").ok());
  std::filesystem::remove_all(dir);
}

// relative_actions: arm-joint targets are changes from the request state, with the
// statistics of those changes; grippers stay absolute; inference adds the state back.
TEST(GpmData, RelativeActionsAreChangesFromTheRequestStateAndInferenceAddsItBack) {
  GpmOptions abs_o = Tiny(Variant::kBaseline, Phase::kPost);
  GpmOptions rel_o = abs_o;
  rel_o.relative_actions = true;
  EXPECT_EQ(std::string::npos, abs_o.ConfigString().find("relative_actions"));
  Expected<GpmOptions> back = GpmOptions::FromConfigString(rel_o.ConfigString());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_TRUE(back->relative_actions);
  EXPECT_TRUE(IsRelativeActionCoordinate(0, 13));
  EXPECT_FALSE(IsRelativeActionCoordinate(0, 14));  // g1 gripper widths
  EXPECT_TRUE(IsRelativeActionCoordinate(2, 1));    // UMI tool position
  EXPECT_FALSE(IsRelativeActionCoordinate(2, 0));   // UMI gripper width

  const PolicyEpisode ep = MakeEpisode("agibot_g1", 40, 11, 8);
  nn::ParameterArena rel_arena(4);
  GpmModel rel(rel_arena, rel_o);
  SetStatistics({ep}, &rel);
  // The statistics are over every (t, k) of a chunk: of a[t+k] - s[t] for joint 0, of
  // a[t+k] for the gripper.
  double sum = 0, sq = 0, n = 0, grip = 0;
  for (int t = 0; t < ep.steps; ++t) {
    for (int k = 0; k < kChunkSteps && t + k < ep.action_steps; ++k) {
      const double d =
          ep.actions[static_cast<size_t>((t + k) * 16)] - ep.state[static_cast<size_t>(t * 16)];
      sum += d;
      sq += d * d;
      n += 1;
      grip += ep.actions[static_cast<size_t>((t + k) * 16 + 14)];
    }
  }
  EXPECT_NEAR(sum / n, rel.action_mean(0)[0], 1e-4);
  EXPECT_NEAR(std::sqrt(sq / n - (sum / n) * (sum / n)), rel.action_std(0)[0], 1e-4);
  EXPECT_NEAR(grip / n, rel.action_mean(0)[14], 1e-4);

  Tokenizer tok = Tokenizer::Parse(rel_o.vocabulary).value();
  GpmBatch b(rel_o, 1);
  const int t = 3;
  FillGpmSample(rel, tok, ep, t, 1, &b, 0);
  for (int k : {0, 7, 29}) {
    for (int j : {0, 13, 14, 15}) {
      const float origin = j < 14 ? ep.state[static_cast<size_t>(t * 16 + j)] : 0.0f;
      const float expected =
          (ep.actions[static_cast<size_t>((t + k) * 16 + j)] - origin - rel.action_mean(0)[j]) /
          rel.action_std(0)[j];
      EXPECT_NEAR(expected, b.actions[static_cast<size_t>(k * 32 + j)], 1e-5) << k << " " << j;
    }
  }

  // The same parameters and statistics under both conventions: the relative policy's
  // chunk is the absolute one plus the state on the arm joints, and equal elsewhere.
  nn::ParameterArena abs_arena(4);
  GpmModel absolute(abs_arena, abs_o);
  for (int e = 0; e < kNumEmbodiments; ++e) {
    absolute.SetStateStatistics(e, rel.state_mean(e), rel.state_std(e));
    absolute.SetActionStatistics(e, rel.action_mean(e), rel.action_std(e));
  }
  const std::string dir = TempDir("relative");
  ASSERT_TRUE(nn::SaveCheckpoint(dir + "/rel.ckpt", rel_o.ConfigString(), rel_arena, {}).ok());
  ASSERT_TRUE(nn::SaveCheckpoint(dir + "/abs.ckpt", abs_o.ConfigString(), abs_arena, {}).ok());
  PolicyObservation obs;
  obs.embodiment = "agibot_g1";
  obs.instruction = kInstructions[0];
  for (int j = 0; j < 16; ++j) obs.state.push_back(0.05f * static_cast<float>(j) - 0.3f);
  obs.images.push_back({"head", 16, 16, std::vector<uint8_t>(16 * 16 * 3, 90)});
  Expected<std::unique_ptr<GpmPolicy>> rp = GpmPolicy::Load(dir + "/rel.ckpt");
  Expected<std::unique_ptr<GpmPolicy>> ap = GpmPolicy::Load(dir + "/abs.ckpt");
  ASSERT_TRUE(rp.ok() && ap.ok());
  Expected<PolicyChunk> rc = (*rp)->Predict(obs, {.flow_steps = 3, .seed = 2});
  Expected<PolicyChunk> ac = (*ap)->Predict(obs, {.flow_steps = 3, .seed = 2});
  ASSERT_TRUE(rc.ok() && ac.ok());
  for (int k = 0; k < kChunkSteps; ++k) {
    for (int j = 0; j < 16; ++j) {
      const size_t at = static_cast<size_t>(k * 16 + j);
      EXPECT_NEAR(ac->native[at] + (j < 14 ? obs.state[static_cast<size_t>(j)] : 0.0f),
                  rc->native[at], 1e-4)
          << k << " " << j;
    }
  }
  std::filesystem::remove_all(dir);
}

// Writes DIR/NAME.h5 (T steps of the family's streams, 32 px head frames) and its
// DIR/NAME.wlam annotation.
void WriteDatasetEpisode(const std::string& dir, const std::string& family,
                         const std::string& embodiment, const std::string& name, int T,
                         bool success = true, bool partial = false) {
  data::Episode ep;
  ep.attrs.embodiment = embodiment;
  ep.attrs.family = family;
  ep.attrs.instruction = "place the eraser on the shelf";
  ep.attrs.task = "eraser";
  ep.attrs.success = success;
  ep.attrs.partial = partial;
  ep.num_steps = T;
  ep.images["head"] = {{size_t(T), 32, 32, 3}, std::vector<uint8_t>(T * 32 * 32 * 3, 100)};
  ep.arrays[data::kTimestamp] = {{size_t(T)}, std::vector<float>(T, 0.0f)};
  if (family == "g1") {
    ep.arrays[data::kStateJointPosition] = {{size_t(T), 14}, std::vector<float>(T * 14, 0.5f)};
    ep.arrays[data::kStateEffectorPosition] = {{size_t(T), 2}, std::vector<float>(T * 2, 0.04f)};
    ep.arrays[data::kActionJointPosition] = {{size_t(T), 14}, std::vector<float>(T * 14, 0.6f)};
    ep.arrays[data::kActionEffectorPosition] = {{size_t(T), 2}, std::vector<float>(T * 2, 0.02f)};
    ep.arrays[data::kObjectPosition] = {{size_t(T), 3}, std::vector<float>(T * 3, 0.45f)};
  }
  ASSERT_TRUE(data::WriteEpisode(dir + "/" + name + ".h5", ep).ok());
  stages::EpisodeAnnotation a;
  a.episode = name;
  a.transitions = T - 1;
  a.latent_dim = kLatentDim;
  a.feature_dim = 12;
  a.z_bar.assign((T - 1) * kLatentDim, 0.25f);
  a.g.assign((T - 1) * 12, 1.0f);
  a.c_seg.assign((T - 1) * 12, 2.0f);
  ASSERT_TRUE(stages::WriteAnnotation(dir + "/" + name + ".wlam", a).ok());
}

// Episode and annotation files on disk to PolicyEpisode: interfaces and SLA target shapes.
TEST(GpmDataset, LoadsEpisodesWithAnnotationsIntoTheInterfaces) {
  const std::string dir = TempDir("data");
  const int T = 6;
  auto write = [&](const std::string& family, const std::string& embodiment,
                   const std::string& name) {
    WriteDatasetEpisode(dir, family, embodiment, name, T);
  };
  write("g1", "agibot_g1", "a");
  write("human", "human_hand", "b");
  stages::PolicyDataOptions opt;
  opt.image_size = 16;
  Expected<std::vector<PolicyEpisode>> eps = stages::LoadPolicyEpisodes(dir, dir, opt);
  ASSERT_TRUE(eps.ok()) << eps.status().ToString();
  ASSERT_EQ(2u, eps->size());
  const PolicyEpisode& g1 = (*eps)[0];
  EXPECT_EQ(size_t(T * 16), g1.state.size());
  EXPECT_EQ(0.04f, g1.state[14]);
  EXPECT_EQ(0.6f, g1.actions[0]);
  EXPECT_EQ(T, g1.action_steps);
  EXPECT_EQ(T - 1, g1.transitions);
  EXPECT_EQ(12, g1.sla_dim);
  EXPECT_EQ(size_t((T - 1) * 12), g1.c_seg.size());
  EXPECT_EQ(size_t(T * 16 * 16 * 3), g1.images[0].size());
  EXPECT_EQ(100, g1.images[0][0]);
  EXPECT_EQ(std::vector<float>(T * 3, 0.45f), g1.object_position);
  const PolicyEpisode& human = (*eps)[1];
  EXPECT_TRUE(human.state.empty());
  EXPECT_TRUE(human.object_position.empty());  // not recorded: no target
  EXPECT_EQ(0, human.action_steps);
  EXPECT_EQ(size_t((T - 1) * 32), human.latents.size());
  std::filesystem::remove_all(dir);
}

// The policy stages skip failed demonstrations but keep partial ones: a partial
// recording's steps are the demonstrator's, stopped by request before the goal.
TEST(GpmDataset, SuccessfulOnlySkipsFailedDemonstrationsAndKeepsPartialOnes) {
  const std::string dir = TempDir("data-partial");
  WriteDatasetEpisode(dir, "g1", "agibot_g1", "a-whole", 6, /*success=*/true);
  WriteDatasetEpisode(dir, "g1", "agibot_g1", "b-failed", 6, /*success=*/false);
  WriteDatasetEpisode(dir, "g1", "agibot_g1", "c-partial", 4, /*success=*/false,
                      /*partial=*/true);
  stages::PolicyDataOptions opt;
  opt.image_size = 16;
  opt.successful_only = true;
  Expected<std::vector<PolicyEpisode>> eps = stages::LoadPolicyEpisodes(dir, dir, opt);
  ASSERT_TRUE(eps.ok()) << eps.status().ToString();
  ASSERT_EQ(2u, eps->size());
  EXPECT_NE((*eps)[0].path.find("a-whole"), std::string::npos);
  EXPECT_FALSE((*eps)[0].partial);
  EXPECT_NE((*eps)[1].path.find("c-partial"), std::string::npos);
  EXPECT_TRUE((*eps)[1].partial);
  EXPECT_EQ(4, (*eps)[1].steps);
  opt.successful_only = false;
  eps = stages::LoadPolicyEpisodes(dir, dir, opt);
  ASSERT_TRUE(eps.ok()) << eps.status().ToString();
  EXPECT_EQ(3u, eps->size());
  std::filesystem::remove_all(dir);
}

// Several episode folders (demonstrations and expert takeovers) read as one dataset, each
// folder's files in name order and the folders in turn; annotations come from one folder
// and an episode without one simply has no latents. A folder that does not exist is named.
TEST(GpmDataset, ReadsSeveralFoldersAsOneDataset) {
  const std::string demos = TempDir("data-demos"), takeovers = TempDir("data-takeovers");
  WriteDatasetEpisode(demos, "g1", "agibot_g1", "b-demo", 6);
  WriteDatasetEpisode(demos, "g1", "agibot_g1", "a-demo", 6);
  WriteDatasetEpisode(takeovers, "g1", "agibot_g1", "a-takeover", 5);
  std::filesystem::remove(takeovers + "/a-takeover.wlam");
  stages::PolicyDataOptions opt;
  opt.image_size = 16;
  Expected<std::vector<PolicyEpisode>> eps =
      stages::LoadPolicyEpisodes(std::vector<std::string>{demos, takeovers}, demos, opt);
  ASSERT_TRUE(eps.ok()) << eps.status().ToString();
  ASSERT_EQ(3u, eps->size());
  EXPECT_NE((*eps)[0].path.find("a-demo"), std::string::npos);
  EXPECT_NE((*eps)[1].path.find("b-demo"), std::string::npos);
  EXPECT_NE((*eps)[2].path.find("a-takeover"), std::string::npos);
  EXPECT_EQ(5, (*eps)[2].steps);
  EXPECT_FALSE((*eps)[0].latents.empty());
  EXPECT_TRUE((*eps)[2].latents.empty());
  EXPECT_EQ(stages::ResolvePaths("/jobs/j/5-gpm_post", "../0-record,,/data/more"),
            (std::vector<std::string>{"/jobs/j/0-record", "/data/more"}));
  eps = stages::LoadPolicyEpisodes(std::vector<std::string>{demos, demos + "-missing"}, "", opt);
  ASSERT_FALSE(eps.ok());
  EXPECT_NE(eps.status().message().find(demos + "-missing"), std::string::npos)
      << eps.status().ToString();
  std::filesystem::remove_all(demos);
  std::filesystem::remove_all(takeovers);
}

}  // namespace
}  // namespace wla3::models::gpm
