#include "wla3/stages/open_loop_eval.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <utility>

#include "wla3/models/gpm/tokenizer.h"
#include "wla3/tensor/ops.h"
#include "wla3/tensor/rng.h"

namespace wla3::stages {
namespace {

namespace gpm = models::gpm;

// The agibot_g1 interface: 14 arm joints (rad), then 2 gripper widths (m)
// (models/gpm/inference.h).
constexpr int kG1Embodiment = 0;
constexpr int kG1ArmJoints = 14;

// Squared errors of one predictor, standardised and (agibot_g1) native.
struct Sums {
  double se = 0, n = 0;
  double joint_se = 0, joint_n = 0, gripper_se = 0, gripper_n = 0;
  // `scale`: the action's standard deviation, native units per standardised unit.
  void Add(double predicted, double target, double scale, int j, bool g1) {
    const double d = predicted - target;
    se += d * d;
    n += 1;
    if (!g1) return;
    const double native = d * scale;
    if (j < kG1ArmJoints) {
      joint_se += native * native;
      joint_n += 1;
    } else {
      gripper_se += native * native;
      gripper_n += 1;
    }
  }
  OpenLoopScore Score() const {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {n > 0 ? se / n : nan, joint_n > 0 ? std::sqrt(joint_se / joint_n) : nan,
            gripper_n > 0 ? std::sqrt(gripper_se / gripper_n) : nan};
  }
};

// Training steps grouped by (embodiment, task), with their standardised states.
class NearestDemo {
 public:
  NearestDemo(const gpm::GpmModel& model, const std::vector<gpm::PolicyEpisode>& training)
      : model_(model), training_(training) {
    for (size_t e = 0; e < training.size(); ++e) {
      const gpm::PolicyEpisode& ep = training[e];
      const int emb = ep.embodiment_index();
      if (emb < 0 || ep.state.empty() || ep.action_steps == 0) continue;
      Group& g = groups_[{emb, ep.task}];
      const int ds = gpm::NativeStateDim(ep.embodiment);
      for (int t = 0; t < ep.action_steps; ++t) {
        g.items.emplace_back(static_cast<int>(e), t);
        for (int j = 0; j < ds; ++j) g.states.push_back(Standardised(ep, t, j));
      }
    }
  }

  // The training (episode, step) nearest `ep` at step t, or {-1, -1}.
  std::pair<int, int> Find(const gpm::PolicyEpisode& ep, int t) const {
    auto it = groups_.find({ep.embodiment_index(), ep.task});
    if (it == groups_.end() || ep.state.empty()) return {-1, -1};
    const int ds = gpm::NativeStateDim(ep.embodiment);
    std::vector<float> q(static_cast<size_t>(ds));
    for (int j = 0; j < ds; ++j) q[static_cast<size_t>(j)] = Standardised(ep, t, j);
    const Group& g = it->second;
    double best = std::numeric_limits<double>::infinity();
    size_t arg = 0;
    for (size_t i = 0; i < g.items.size(); ++i) {
      double d = 0;
      for (int j = 0; j < ds; ++j) {
        const double diff = g.states[i * static_cast<size_t>(ds) + static_cast<size_t>(j)] -
                            q[static_cast<size_t>(j)];
        d += diff * diff;
      }
      if (d < best) {
        best = d;
        arg = i;
      }
    }
    return g.items[arg];
  }
  const gpm::PolicyEpisode& episode(int e) const { return training_[static_cast<size_t>(e)]; }

 private:
  struct Group {
    std::vector<std::pair<int, int>> items;
    std::vector<float> states;  // items x ds
  };
  float Standardised(const gpm::PolicyEpisode& ep, int t, int j) const {
    const int emb = ep.embodiment_index();
    const int ds = gpm::NativeStateDim(ep.embodiment);
    return (ep.state[static_cast<size_t>(t * ds + j)] - model_.state_mean(emb)[j]) /
           model_.state_std(emb)[j];
  }
  const gpm::GpmModel& model_;
  const std::vector<gpm::PolicyEpisode>& training_;
  std::map<std::pair<int, std::string>, Group> groups_;
};

// The object head's squared 3-D error in metres, and that of answering the training
// mean (0 in standardised units), summed over samples.
struct ObjectError {
  double se = 0, se_mean = 0, n = 0;
  void Add(const float* hat, const float* target, const float* sd) {
    for (int j = 0; j < 3; ++j) {
      const double err = (hat[j] - target[j]) * static_cast<double>(sd[j]);
      const double off = target[j] * static_cast<double>(sd[j]);
      se += err * err;
      se_mean += off * off;
    }
    n += 1;
  }
  double Rmse(double sum) const { return n > 0 ? std::sqrt(sum / n) : NAN; }
};

}  // namespace

OpenLoopEvaluation EvaluateOpenLoop(const gpm::GpmModel& model,
                                    const std::vector<gpm::PolicyEpisode>& held_out,
                                    const std::vector<gpm::PolicyEpisode>& training,
                                    const OpenLoopOptions& options) {
  tensor::NoGradGuard no_grad;
  const gpm::GpmOptions& o = model.options();
  const gpm::Tokenizer tok = gpm::Tokenizer::Parse(o.vocabulary).value();
  std::vector<std::pair<int, int>> items;
  for (size_t e = 0; e < held_out.size(); ++e) {
    for (int t = 0; t < held_out[e].action_steps; t += std::max(options.stride, 1)) {
      items.emplace_back(static_cast<int>(e), t);
    }
  }
  OpenLoopEvaluation ev;
  ev.chunks = static_cast<int64_t>(items.size());
  const NearestDemo nearest(model, training);
  Sums policy, mean, hold, demo;
  double se_first = 0, se0_first = 0, count_first = 0;
  ObjectError object_all, object_start;
  const int64_t batch = 16, W = o.chunk_width(), off = o.HasLatentBranch() ? gpm::kLatentDim : 0;
  for (size_t begin = 0; begin < items.size(); begin += batch) {
    const int64_t n = std::min<int64_t>(batch, static_cast<int64_t>(items.size() - begin));
    gpm::GpmBatch b(o, n);
    for (int64_t i = 0; i < n; ++i) {
      const auto [e, t] = items[begin + static_cast<size_t>(i)];
      gpm::FillGpmSample(model, tok, held_out[static_cast<size_t>(e)], t,
                         tensor::HashCounter(options.seed, begin + static_cast<size_t>(i)), &b, i);
    }
    const std::vector<float> x = model.Sample(b, options.flow_steps).ToVector();
    if (o.locate_object) {
      const std::vector<float> hat = model.LocateObject(b).ToVector();
      for (int64_t i = 0; i < n; ++i) {
        if (b.object_mask[static_cast<size_t>(i)] == 0.0f) continue;
        const float* h = hat.data() + i * 3;
        const float* target = b.object_position.data() + i * 3;
        object_all.Add(h, target, model.object_std());
        if (items[begin + static_cast<size_t>(i)].second == 0)
          object_start.Add(h, target, model.object_std());
      }
    }
    for (int64_t i = 0; i < n; ++i) {
      const auto [e, t] = items[begin + static_cast<size_t>(i)];
      const gpm::PolicyEpisode& ep = held_out[static_cast<size_t>(e)];
      const int emb = ep.embodiment_index();
      const bool g1 = emb == kG1Embodiment;
      const int ds = gpm::NativeStateDim(ep.embodiment), da = gpm::NativeActionDim(ep.embodiment);
      const float* am = model.action_mean(emb);
      const float* as = model.action_std(emb);
      const auto [ne, nt] = nearest.Find(ep, t);
      for (int k = 0; k < gpm::kChunkSteps; ++k) {
        for (int j = 0; j < gpm::kActionDim; ++j) {
          const size_t a = static_cast<size_t>((i * gpm::kChunkSteps + k) * gpm::kActionDim + j);
          if (b.action_mask[a] == 0.0f) continue;
          const double target = b.actions[a];
          const double predicted = x[static_cast<size_t>((i * gpm::kChunkSteps + k) * W + off + j)];
          policy.Add(predicted, target, as[j], j, g1);
          mean.Add(0.0, target, as[j], j, g1);
          const float* origin =
              ep.state.empty() ? nullptr : ep.state.data() + static_cast<size_t>(t) * ds;
          const float shift = gpm::ActionOrigin(o, emb, origin, j);
          if (j < ds && origin != nullptr) {
            const double held = (origin[j] - shift - am[j]) / as[j];
            hold.Add(held, target, as[j], j, g1);
          }
          if (ne >= 0) {
            const gpm::PolicyEpisode& d = nearest.episode(ne);
            const int row = std::min(nt + k, d.action_steps - 1);
            const double replayed =
                (d.actions[static_cast<size_t>(row * da + j)] - shift - am[j]) / as[j];
            demo.Add(replayed, target, as[j], j, g1);
          }
          if (k == 0) {
            se_first += (predicted - target) * (predicted - target);
            se0_first += target * target;
            count_first += 1;
          }
        }
      }
    }
  }
  ev.coordinates = policy.n;
  ev.policy = policy.Score();
  ev.mean_action = mean.Score();
  ev.hold_state = hold.Score();
  ev.nearest_demo = demo.Score();
  ev.object_rmse_m = object_all.Rmse(object_all.se);
  ev.object_rmse_m_mean = object_all.Rmse(object_all.se_mean);
  ev.object_rmse_m_start = object_start.Rmse(object_start.se);
  ev.object_rmse_m_start_mean = object_start.Rmse(object_start.se_mean);
  if (count_first > 0) {
    ev.mse_first_step = se_first / count_first;
    ev.mse_first_step_mean_action = se0_first / count_first;
  }
  return ev;
}

}  // namespace wla3::stages
