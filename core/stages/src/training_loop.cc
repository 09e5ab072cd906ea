#include "wla3/stages/training_loop.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <utility>

#include "wla3/collective/overlapped_allreduce.h"
#include "wla3/common/check.h"
#include "wla3/common/hash.h"
#include "wla3/common/log.h"
#include "wla3/tensor/leaf_watch.h"

namespace wla3::stages {

using collective::Allreduce;
using collective::AllreduceOptions;
using collective::Broadcast;
using collective::Communicator;
using collective::CommunicatorOptions;
using collective::Generation;
using collective::Membership;

namespace {

// uint64 <-> four exact 16-bit floats, so integers survive float collectives.
void PutU64(float* out, uint64_t v) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<float>((v >> (16 * i)) & 0xffff);
}
uint64_t GetU64(const float* in) {
  uint64_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint64_t>(in[i]) << (16 * i);
  return v;
}

double Ms(int64_t a, int64_t b) { return (b - a) / 1e6; }

}  // namespace

struct TrainingLoop::Impl {
  Impl(DataParallelModel* m, collective::Transport* t, TrainingLoopOptions opts)
      : model(m),
        transport(t),
        o(std::move(opts)),
        arena(m->arena()),
        opt(arena, o.adamw),
        membership(t, o.membership),
        comm(t, MakeCommOptions()),
        grads_ar(&comm, AllreduceOptions{o.algorithm, o.bucket_floats}),
        small_ar(&comm, AllreduceOptions{o.algorithm, size_t{1} << 20}),
        bcast(&comm),
        exchange(&grads_ar),
        watch(&arena, static_cast<int>(arena.params().size()),
              [this](int leaf) { OnLeafFinal(leaf); }) {
    nb = model->num_branches();
    P = arena.size();
    // Parameter i owns [offset_i, offset_{i+1}): its alignment padding goes with it, so
    // the ranges cover the buffer and a bucket is final when its ranges are.
    const std::vector<nn::ParamInfo>& params = arena.params();
    leaf_range.resize(params.size());
    for (size_t i = 0; i < params.size(); ++i) {
      leaf_range[i] = {params[i].offset, i + 1 < params.size() ? params[i + 1].offset : P};
    }
    leaf_final.assign(params.size(), 0);
    if (o.branch_weights.empty()) o.branch_weights.assign(nb, 1.0f);
    if (o.branch_normalise.empty()) o.branch_normalise.assign(nb, o.normalise);
    if (o.branch_weights.size() != size_t(nb) || o.branch_normalise.size() != size_t(nb)) {
      // Reported by Run (the constructor cannot fail); sized so that nothing below
      // reads past the vectors meanwhile.
      config_error = Status::InvalidArgument(
          "TrainingLoopOptions: the model has " + std::to_string(nb) + " branches, but " +
          std::to_string(o.branch_weights.size()) + " branch_weights and " +
          std::to_string(o.branch_normalise.size()) + " branch_normalise were given");
      o.branch_weights.resize(nb, 0.0f);
      o.branch_normalise.resize(nb, false);
    }
    ema.assign(nb, 0.0f);
    ema_valid.assign(nb, 0.0f);
    new_ema.assign(nb, 0.0f);
    weights.assign(nb, 0.0f);
    loss.assign(nb, 0.0f);
    small.assign(2 * nb + 1, 0.0f);
    hashes.assign(4 * collective::kMaxMembers, 0.0f);
    state.assign(3 * P + 2 * nb + 16, 0.0f);
    c_params.assign(P, 0.0f);
    c_m.assign(P, 0.0f);
    c_v.assign(P, 0.0f);
    report.branch_loss.assign(nb, 0.0f);
    report.ema.assign(nb, 0.0f);
    Commit();
  }

  CommunicatorOptions MakeCommOptions() {
    CommunicatorOptions c;
    c.timeout_ms = o.timeout_ms;
    c.abort_check = [this] {
      // The exchange's guard first: it ends a stalled overlapped exchange (see
      // OverlappedAllreduce::Finish) whatever the membership says.
      WLA3_RETURN_IF_ERROR(exchange.CheckAbort());
      return membership.CheckView(comm.view());
    };
    return c;
  }

  void Commit() {
    std::memcpy(c_params.data(), arena.data(), P * sizeof(float));
    std::memcpy(c_m.data(), opt.m().data(), P * sizeof(float));
    std::memcpy(c_v.data(), opt.v().data(), P * sizeof(float));
    c_ema = ema;
    c_ema_valid = ema_valid;
    c_step = step;
    c_skipped = skipped;
    c_adam_step = opt.step();
    c_adam_skipped = opt.skipped_steps();
    membership.SetCommittedStep(static_cast<uint64_t>(step));
  }

  void Rollback() {
    std::memcpy(arena.data(), c_params.data(), P * sizeof(float));
    opt.RestoreState(c_m, c_v, c_adam_step, c_adam_skipped);
    ema = c_ema;
    ema_valid = c_ema_valid;
    step = c_step;
    skipped = c_skipped;
  }

  void Pack() {
    float* s = state.data();
    std::memcpy(s, arena.data(), P * sizeof(float));
    std::memcpy(s + P, opt.m().data(), P * sizeof(float));
    std::memcpy(s + 2 * P, opt.v().data(), P * sizeof(float));
    float* tail = s + 3 * P;
    std::memcpy(tail, ema.data(), nb * sizeof(float));
    std::memcpy(tail + nb, ema_valid.data(), nb * sizeof(float));
    PutU64(tail + 2 * nb, static_cast<uint64_t>(step));
    PutU64(tail + 2 * nb + 4, static_cast<uint64_t>(skipped));
    PutU64(tail + 2 * nb + 8, static_cast<uint64_t>(opt.step()));
    PutU64(tail + 2 * nb + 12, static_cast<uint64_t>(opt.skipped_steps()));
  }

  void Unpack() {
    const float* s = state.data();
    std::memcpy(arena.data(), s, P * sizeof(float));
    const float* tail = s + 3 * P;
    opt.RestoreState(std::vector<float>(s + P, s + 2 * P), std::vector<float>(s + 2 * P, s + 3 * P),
                     static_cast<int64_t>(GetU64(tail + 2 * nb + 8)),
                     static_cast<int64_t>(GetU64(tail + 2 * nb + 12)));
    std::memcpy(ema.data(), tail, nb * sizeof(float));
    std::memcpy(ema_valid.data(), tail + nb, nb * sizeof(float));
    step = static_cast<int64_t>(GetU64(tail + 2 * nb));
    skipped = static_cast<int64_t>(GetU64(tail + 2 * nb + 4));
  }

  // Forms the generation after `last`, connects to it and adopts the root's state.
  // Errors from Form (too few members) are final; the others may be retried.
  Status Reform(uint32_t last, bool* final_error) {
    *final_error = false;
    Expected<Generation> g = membership.Form(last, Deadline::InMillis(o.form_timeout_ms));
    if (!g.ok()) {
      *final_error = true;
      return g.status();
    }
    WLA3_RETURN_IF_ERROR(
        comm.SetGeneration(g->id, g->members, Deadline::InMillis(o.form_timeout_ms)));
    membership.SetActive(*g);
    int root = 0;
    for (int r = 0; r < comm.world(); ++r) {
      if (comm.member(r) == g->root) root = r;
    }
    if (comm.rank() == root) Pack();
    WLA3_RETURN_IF_ERROR(bcast.Run(root, state.data(), state.size(), g->root_step));
    if (comm.rank() != root) Unpack();
    Commit();
    WLA3_LOG(kInfo, "train") << "member " << transport->member() << ": generation " << g->id
                             << " members " << collective::FormatMembers(g->view) << " rank "
                             << comm.rank() << "/" << comm.world() << ", state of member "
                             << g->root << " at step " << step;
    return Status::Ok();
  }

  Status CompareHashes() {
    const int world = comm.world();
    std::fill_n(hashes.begin(), 4 * world, 0.0f);
    const uint64_t mine = arena.Hash();
    PutU64(hashes.data() + 4 * comm.rank(), mine);
    WLA3_RETURN_IF_ERROR(small_ar.Run(hashes.data(), 4 * world, static_cast<uint64_t>(step)));
    for (int r = 0; r < world; ++r) {
      const uint64_t theirs = GetU64(hashes.data() + 4 * r);
      if (theirs != mine) {
        return Status::Corruption("parameter hashes differ after step " + std::to_string(step) +
                                  " of generation " + std::to_string(comm.generation()) +
                                  ": rank " + std::to_string(comm.rank()) + " has " + Hex64(mine) +
                                  ", rank " + std::to_string(r) + " has " + Hex64(theirs));
      }
    }
    report.param_hash = mine;
    return Status::Ok();
  }

  bool UseOverlap() const {
    if (comm.world() < 2) return false;
    switch (o.overlap) {
      case ExchangeOverlap::kOn:
        return true;
      case ExchangeOverlap::kOff:
        return false;
      case ExchangeOverlap::kAuto:
        break;
    }
    return !transport->shared_memory();
  }

  bool InjectNanHere() const {
    return step >= o.inject_nan_step && step < o.inject_nan_step + o.inject_nan_count &&
           transport->member() == o.inject_nan_member && P > 0;
  }

  // The watch's callback (on this thread, during Backward) and the end-of-backward
  // sweep: parameter `leaf`'s gradient is final, so its range may be sent.
  void OnLeafFinal(int leaf) {
    if (!exchanging || leaf_final[size_t(leaf)]) return;
    leaf_final[size_t(leaf)] = 1;
    const auto [begin, end] = leaf_range[size_t(leaf)];
    // The same element as without overlap, written once nothing else will write it.
    if (begin == 0 && InjectNanHere()) arena.grads()[0] = std::nanf("");
    exchange.MarkFinal(begin, end);
  }

  Status Step(bool* admit) {
    const int world = comm.world();
    const int rank = comm.rank();
    const int64_t B = o.global_batch;
    const int64_t begin = rank * B / world, end = (rank + 1) * B / world;
    const bool overlap = UseOverlap();
    const int64_t t0 = MonotonicNanos();
    arena.ZeroGrad();
    {
      // The model's tape, made in Forward, binds the watch and notes which op uses each
      // parameter first; it reports them during Backward.
      tensor::LeafWatchScope scope(overlap ? &watch : nullptr);
      model->Forward(step, begin, end, small.data(), small.data() + nb);
    }
    // Rank 0 decides for everyone whether waiting joiners are admitted after this step.
    small[2 * nb] =
        (rank == 0 && world < o.membership.max_world && membership.Joining() != 0) ? 1.0f : 0.0f;
    const int64_t t1 = MonotonicNanos();
    WLA3_RETURN_IF_ERROR(small_ar.Run(small.data(), small.size(), static_cast<uint64_t>(step)));
    const int64_t t2 = MonotonicNanos();
    *admit = small[2 * nb] > 0.0f;
    for (int b = 0; b < nb; ++b) {
      const float d = small[b], n = small[nb + b];
      if (d > 0.0f) {
        loss[b] = n / d;
        new_ema[b] =
            ema_valid[b] > 0.0f ? o.ema_rho * ema[b] + (1.0f - o.ema_rho) * loss[b] : loss[b];
        const float norm = o.branch_normalise[b] ? std::max(new_ema[b], 1e-12f) : 1.0f;
        weights[b] = o.branch_weights[b] / (d * norm);
      } else {
        loss[b] = std::nanf("");
        new_ema[b] = ema[b];
        weights[b] = 0.0f;
      }
    }
    double comm_ms = 0;
    int64_t t3 = 0, t4 = 0, backward_end = 0;
    if (overlap) {
      std::fill(leaf_final.begin(), leaf_final.end(), uint8_t{0});
      exchange.Start(arena.grads(), P, static_cast<uint64_t>(step));
      exchanging = true;
      model->Backward(weights.data());
      backward_end = MonotonicNanos();
      // Whatever the tape did not report (a model without a tape, a rank without
      // samples) is final now.
      for (size_t i = 0; i < leaf_final.size(); ++i) OnLeafFinal(static_cast<int>(i));
      exchanging = false;
      t3 = MonotonicNanos();
      const Status exchanged = exchange.Finish();
      t4 = MonotonicNanos();
      comm_ms = exchange.busy_ms();
      WLA3_RETURN_IF_ERROR(exchanged);
    } else {
      model->Backward(weights.data());
      if (InjectNanHere()) arena.grads()[0] = std::nanf("");
      t3 = MonotonicNanos();
      backward_end = t3;
      WLA3_RETURN_IF_ERROR(grads_ar.Run(arena.grads(), P, static_cast<uint64_t>(step)));
      t4 = MonotonicNanos();
      comm_ms = Ms(t3, t4);
    }
    // The reduced gradient has the same bits on every rank, so this decision is too.
    const bool finite = nn::GradsFinite(arena);
    const float learning_rate = o.LearningRateAt(step);
    report.grad_norm = std::numeric_limits<double>::quiet_NaN();
    if (finite) {
      report.grad_norm = opt.Step(learning_rate).grad_norm;
      for (int b = 0; b < nb; ++b) {
        if (small[b] > 0.0f) {
          ema[b] = new_ema[b];
          ema_valid[b] = 1.0f;
        }
      }
    } else {
      ++skipped;
      WLA3_LOG(kWarning, "train") << "step " << step
                                  << ": non-finite gradient, skipped on every rank";
    }
    const int64_t t5 = MonotonicNanos();
    report.step = step;
    ++step;
    report.param_hash = 0;
    if (step % o.hash_every == 0 || step == o.steps) WLA3_RETURN_IF_ERROR(CompareHashes());
    report.generation = comm.generation();
    report.world = world;
    report.rank = rank;
    report.skipped = !finite;
    report.learning_rate = learning_rate;
    report.branch_loss = loss;
    report.ema = ema;
    if (o.trace && o.trace->Wants(report.step)) {
      StepTrace& tr = *o.trace;
      const int64_t s = report.step;
      tr.Record("forward", TraceTrack::kLoop, s, t0, t1);
      tr.Record("loss sync", TraceTrack::kLoop, s, t1, t2);
      tr.Record("backward", TraceTrack::kLoop, s, t2, backward_end);
      if (overlap) {
        tr.Record("exchange wait", TraceTrack::kLoop, s, t3, t4);
        const auto& spans = exchange.bucket_spans();
        for (size_t k = 0; k < spans.size(); ++k)
          if (spans[k].end_ns > 0)
            tr.Record("bucket", TraceTrack::kExchange, s, spans[k].begin_ns, spans[k].end_ns,
                      static_cast<int>(k));
      } else {
        tr.Record("allreduce gradients", TraceTrack::kExchange, s, t3, t4);
      }
      tr.Record("optimizer", TraceTrack::kLoop, s, t4, t5);
    }
    report.compute_ms = Ms(t0, t1) + Ms(t2, t3) + Ms(t4, t5);
    report.wait_ms = Ms(t1, t2);
    report.comm_ms = comm_ms;
    report.comm_wait_ms = Ms(t3, t4);
    report.overlapped = overlap;
    return Status::Ok();
  }

  Status Resume(const TrainingLoopState& r) {
    if (ran) return Status::FailedPrecondition("TrainingLoop::Resume after Run");
    if (r.step < 0 || r.step > o.steps) {
      return Status::InvalidArgument("TrainingLoop::Resume: step " + std::to_string(r.step) +
                                     " is outside [0, " + std::to_string(o.steps) + "]");
    }
    if (r.skipped_steps < 0 || r.skipped_steps > r.step) {
      return Status::InvalidArgument("TrainingLoop::Resume: skipped_steps " +
                                     std::to_string(r.skipped_steps) + " is outside [0, " +
                                     std::to_string(r.step) + "]");
    }
    const bool no_ema = r.ema.empty() && r.ema_valid.empty();
    if (!no_ema && (r.ema.size() != size_t(nb) || r.ema_valid.size() != size_t(nb))) {
      return Status::InvalidArgument("TrainingLoop::Resume: " + std::to_string(r.ema.size()) +
                                     " ema values and " + std::to_string(r.ema_valid.size()) +
                                     " valid flags for a model of " + std::to_string(nb) +
                                     " branches");
    }
    step = r.step;
    skipped = r.skipped_steps;
    for (int b = 0; b < nb; ++b) {
      ema[b] = no_ema ? 0.0f : r.ema[b];
      ema_valid[b] = !no_ema && r.ema_valid[b] ? 1.0f : 0.0f;
    }
    // The arena and the optimiser were loaded by the caller: they are the state to
    // roll back to, and the one a generation's root broadcasts.
    Commit();
    return Status::Ok();
  }

  TrainingLoopState State() const {
    TrainingLoopState s;
    s.step = c_step;
    s.skipped_steps = c_skipped;
    s.ema = c_ema;
    for (float v : c_ema_valid) s.ema_valid.push_back(v > 0.0f);
    return s;
  }

  Expected<TrainingResult> Run(const std::function<bool()>& cancelled,
                               const std::function<void(const StepReport&)>& on_step) {
    WLA3_RETURN_IF_ERROR(config_error);
    ran = true;
    TrainingResult result;
    bool final_error = false;
    Status s = Reform(0, &final_error);
    int reforms = 0;
    auto recover = [&](const Status& why) -> Status {
      Status cause = why;
      while (true) {
        if (++reforms > o.max_reforms) {
          return cause.WithContext("giving up after " + std::to_string(o.max_reforms) +
                                   " membership changes");
        }
        WLA3_LOG(kWarning, "train")
            << "member " << transport->member() << " at step " << step << ": " << cause.ToString()
            << "; rolling back to step " << c_step << " and re-forming";
        Rollback();
        Status r = Reform(comm.generation(), &final_error);
        if (r.ok()) return r;
        if (final_error) return r.WithContext("after " + cause.message());
        cause = r;
      }
    };
    if (!s.ok()) {
      if (final_error) return s;
      WLA3_RETURN_IF_ERROR(recover(s));
    }
    const int64_t t_start = MonotonicNanos();
    const int64_t first_step = step;
    int64_t skipped_in_a_row = 0;  // the same on every rank: the decision is on reduced bits
    while (step < o.steps) {
      if (cancelled && cancelled()) {
        return Status::Cancelled("training cancelled at step " + std::to_string(step));
      }
      bool admit = false;
      s = Step(&admit);
      if (s.ok()) {
        Commit();
        skipped_in_a_row = report.skipped ? skipped_in_a_row + 1 : 0;
        if (skipped_in_a_row > o.max_skipped_steps) {
          return Status::OutOfRange(
              "training diverged: steps " + std::to_string(report.step - skipped_in_a_row + 1) +
              ".." + std::to_string(report.step) + " (" + std::to_string(skipped_in_a_row) +
              " in a row) had a non-finite gradient; max_skipped_steps is " +
              std::to_string(o.max_skipped_steps));
        }
        result.compute_ms += report.compute_ms;
        result.comm_ms += report.comm_ms;
        result.comm_wait_ms += report.comm_wait_ms;
        result.wait_ms += report.wait_ms;
        if (on_step) on_step(report);
        if (admit) {
          WLA3_LOG(kInfo, "train") << "admitting joiners after step " << report.step;
          s = Reform(comm.generation(), &final_error);
          if (!s.ok() && final_error) return s;
          if (!s.ok()) WLA3_RETURN_IF_ERROR(recover(s));
        }
        continue;
      }
      const Code c = s.code();
      if (c != Code::kUnavailable && c != Code::kTimeout && c != Code::kFailedPrecondition)
        return s;
      WLA3_RETURN_IF_ERROR(recover(s));
    }
    if (step > 0 && skipped >= step) {
      return Status::OutOfRange("training diverged: every one of its " + std::to_string(step) +
                                " steps had a non-finite gradient; no step updated the model");
    }
    const double seconds = (MonotonicNanos() - t_start) / 1e9;
    result.steps = step;
    result.skipped_steps = skipped;
    result.generation = comm.generation();
    result.world = comm.world();
    result.reforms = reforms;
    result.param_hash = arena.Hash();
    result.ema = ema;
    result.branch_loss = loss;
    result.samples_per_s = seconds > 0 ? (step - first_step) * o.global_batch / seconds : 0;
    membership.SetLeaving();
    return result;
  }

  DataParallelModel* model;
  collective::Transport* transport;
  TrainingLoopOptions o;
  nn::ParameterArena& arena;
  nn::AdamW opt;
  Membership membership;
  Communicator comm;
  Allreduce grads_ar;
  Allreduce small_ar;
  Broadcast bcast;
  // Overlapped exchange: the thread that reduces buckets during Backward, and the
  // watch that tells it which parameters are final.
  collective::OverlappedAllreduce exchange;
  tensor::LeafWatch watch;
  std::vector<std::pair<size_t, size_t>> leaf_range;  // per parameter, in floats
  std::vector<uint8_t> leaf_final;                    // per parameter, this step
  bool exchanging = false;                            // while an overlapped Backward runs
  int nb = 0;
  size_t P = 0;
  int64_t step = 0, skipped = 0;
  std::vector<float> ema, ema_valid, new_ema, weights, loss, small, hashes, state;
  std::vector<float> c_params, c_m, c_v, c_ema, c_ema_valid;
  int64_t c_step = 0, c_skipped = 0, c_adam_step = 0, c_adam_skipped = 0;
  StepReport report;
  Status config_error = Status::Ok();
  bool ran = false;
};

TrainingLoop::TrainingLoop(DataParallelModel* model, collective::Transport* transport,
                           TrainingLoopOptions options) {
  Status s = options.Validate();
  WLA3_CHECK(s.ok()) << s.ToString();
  impl_ = std::make_unique<Impl>(model, transport, std::move(options));
}

TrainingLoop::~TrainingLoop() = default;

Status TrainingLoop::Resume(const TrainingLoopState& state) { return impl_->Resume(state); }

nn::AdamW& TrainingLoop::optimizer() { return impl_->opt; }

const nn::AdamW& TrainingLoop::optimizer() const { return impl_->opt; }

TrainingLoopState TrainingLoop::state() const { return impl_->State(); }

Expected<TrainingResult> TrainingLoop::Run(const std::function<bool()>& cancelled,
                                           const std::function<void(const StepReport&)>& on_step) {
  return impl_->Run(cancelled, on_step);
}

}  // namespace wla3::stages
