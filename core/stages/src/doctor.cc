#include "wla3/stages/doctor.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "wla3/common/clock.h"

namespace wla3::stages {
namespace {

using nlohmann::json;

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t i =
      size_t(std::min<double>(double(v.size() - 1), std::floor(q * double(v.size() - 1) + 0.5)));
  return v[i];
}

// Retries `req` until the coordinator answers, the outage tolerance runs out, or the
// attempt is cancelled.
Status AwaitCoordinator(StageContext& ctx, jobs::EchoRequestMsg req, int64_t timeout_ms,
                        int64_t outage_ms) {
  Deadline give_up = Deadline::InMillis(outage_ms);
  ctx.reporter->Log("no reply from the coordinator; retrying for up to " +
                    std::to_string(outage_ms / 1000) + " s");
  Status last = Status::Timeout("no reply within timeout_ms");
  while (!give_up.Expired()) {
    if (ctx.cancel->cancelled()) return Status::Cancelled("doctor cancelled while waiting");
    int64_t bound = std::min<int64_t>(
        timeout_ms,
        std::chrono::duration_cast<std::chrono::milliseconds>(give_up.Remaining()).count() + 1);
    req.request_id += "r";
    auto rep = ctx.echo(req, Deadline::InMillis(bound));
    if (rep.ok()) return Status::Ok();
    last = rep.status();
    if (!ctx.cancel->SleepFor(std::chrono::milliseconds(100)))
      return Status::Cancelled("doctor cancelled while waiting");
  }
  return last.WithContext("still no reply after outage_tolerance_ms " + std::to_string(outage_ms));
}

class DoctorStage final : public Stage {
 public:
  Expected<std::string> Run(StageContext& ctx) override {
    const auto& o = ctx.options;
    const int64_t rounds = o.GetInt("rounds");
    const int n = int(o.GetInt("gemm_n"));
    const int repeats = int(o.GetInt("gemm_repeats"));
    const int threads = int(o.GetInt("threads"));
    const int64_t pings = o.GetInt("ping_count");
    const int64_t payload = o.GetInt("payload_bytes");
    const int64_t bw_msgs = o.GetInt("bandwidth_messages");
    const int64_t interval_ms = o.GetInt("round_interval_ms");
    const int64_t timeout_ms = o.GetInt("timeout_ms");
    const int64_t outage_ms = o.GetInt("outage_tolerance_ms");
    const double min_gflops = o.GetFloat("min_gflops");
    if (!ctx.echo) return Status::FailedPrecondition("doctor: the worker gave no echo channel");

    int64_t first = 0;
    if (!ctx.attempt.resume_path.empty()) {
      auto text =
          ReadFile((std::filesystem::path(ctx.attempt.resume_path) / "doctor.json").string());
      if (text.ok()) {
        json j = json::parse(*text, nullptr, false);
        if (j.is_object() && j.contains("round") && j["round"].is_number_integer())
          first = std::clamp<int64_t>(j["round"].get<int64_t>(), 0, rounds);
      }
      ctx.reporter->Log("resuming after round " + std::to_string(first) + " from " +
                        ctx.attempt.resume_path);
    }

    std::vector<double> rtts_us;
    double best_gflops = 0;
    double bw_sum = 0;
    int64_t measured = 0;
    uint64_t request_no = 0;
    const std::string me = ctx.attempt.worker_id;
    std::vector<uint8_t> small(64, 0x5a);
    std::vector<uint8_t> big(size_t(payload), 0xa5);

    ctx.reporter->Progress(first, rounds, {});
    for (int64_t round = first; round < rounds; ++round) {
      if (ctx.cancel->cancelled())
        return Status::Cancelled("doctor cancelled in round " + std::to_string(round + 1));
      double gflops =
          MeasureGemmGflops(n, repeats, threads,
                            ctx.attempt.seed + uint64_t(ctx.attempt.rank) * 7919 + uint64_t(round));
      best_gflops = std::max(best_gflops, gflops);

      std::vector<double> round_rtts;
      for (int64_t i = 0; i < pings; ++i) {
        if (ctx.cancel->cancelled())
          return Status::Cancelled("doctor cancelled while probing latency");
        jobs::EchoRequestMsg req;
        req.request_id = me + "-" + std::to_string(++request_no);
        req.client_id = me;
        req.echo_payload = true;
        req.payload = small;
        int64_t t0 = MonotonicNanos();
        auto rep = ctx.echo(req, Deadline::InMillis(timeout_ms));
        int64_t t1 = MonotonicNanos();
        if (!rep.ok()) {
          // No reply: the coordinator may be restarting. Wait for it (bounded), and
          // measure the next probe instead of this one.
          Status s = AwaitCoordinator(ctx, req, timeout_ms, outage_ms);
          if (!s.ok()) return s.WithContext("doctor latency probe to the coordinator");
          --i;
          continue;
        }
        if (rep->payload != small)
          return Status::Corruption("doctor: the coordinator echoed different bytes");
        round_rtts.push_back(double(t1 - t0) / 1e3);
      }
      rtts_us.insert(rtts_us.end(), round_rtts.begin(), round_rtts.end());

      int64_t t0 = MonotonicNanos();
      for (int64_t i = 0; i < bw_msgs; ++i) {
        if (ctx.cancel->cancelled())
          return Status::Cancelled("doctor cancelled while probing bandwidth");
        jobs::EchoRequestMsg req;
        req.request_id = me + "-" + std::to_string(++request_no);
        req.client_id = me;
        req.echo_payload = false;
        req.payload = big;
        auto rep = ctx.echo(req, Deadline::InMillis(timeout_ms));
        if (!rep.ok()) {
          Status s = AwaitCoordinator(ctx, req, timeout_ms, outage_ms);
          if (!s.ok()) return s.WithContext("doctor bandwidth probe to the coordinator");
          t0 = MonotonicNanos();  // the outage is not bandwidth: measure afresh
          i = -1;
          continue;
        }
        if (int64_t(rep->received_bytes) != payload)
          return Status::Corruption("doctor: the coordinator received " +
                                    std::to_string(rep->received_bytes) + " of " +
                                    std::to_string(payload) + " bytes");
      }
      double secs = double(MonotonicNanos() - t0) / 1e9;
      double mbps = secs > 0 ? double(payload * bw_msgs) / secs / 1e6 : 0;
      bw_sum += mbps;
      ++measured;

      if (ctx.attempt.rank == 0 && ctx.CheckpointDue(round + 1, 1)) {
        auto dir = ctx.CheckpointPath(round + 1);
        if (!dir.ok()) return dir.status();
        json ck = {{"round", round + 1}, {"attempt", ctx.attempt.attempt_id}};
        Status s =
            WriteFileAtomic((std::filesystem::path(*dir) / "doctor.json").string(), ck.dump());
        if (!s.ok()) return s;
        ctx.reporter->Checkpoint(round + 1, *dir);
      }
      ctx.reporter->Progress(round + 1, rounds,
                             {{"gflops", gflops},
                              {"rtt_us_p50", Percentile(round_rtts, 0.5)},
                              {"bandwidth_MBps", mbps}});
      if (interval_ms > 0 && round + 1 < rounds &&
          !ctx.cancel->SleepFor(std::chrono::milliseconds(interval_ms)))
        return Status::Cancelled("doctor cancelled between rounds");
    }
    if (min_gflops > 0 && best_gflops < min_gflops)
      return Status::FailedPrecondition("worker " + me + " measured " +
                                        std::to_string(best_gflops) +
                                        " GFLOP/s, below min_gflops " + std::to_string(min_gflops));
    auto round1 = [](double v, double scale) { return std::round(v * scale) / scale; };
    nlohmann::ordered_json row = {
        {"host", ctx.host},
        {"cores", ctx.cores},
        {"gflops", round1(best_gflops, 10)},
        {"rtt_us_p50", round1(Percentile(rtts_us, 0.5), 100)},
        {"rtt_us_p99", round1(Percentile(rtts_us, 0.99), 100)},
        {"bandwidth_MBps", round1(measured ? bw_sum / double(measured) : 0, 10)},
        {"rounds", measured}};
    return row.dump();
  }
};

}  // namespace

double MeasureGemmGflops(int n, int repeats, int threads, uint64_t seed) {
  int old = Eigen::nbThreads();
  if (threads > 0) Eigen::setNbThreads(threads);
  std::srand(unsigned(seed));  // Eigen's Random() draws from rand()
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(n, n);
  Eigen::MatrixXf b = Eigen::MatrixXf::Random(n, n);
  Eigen::MatrixXf c(n, n);
  double best = 0;
  for (int r = 0; r < repeats; ++r) {
    int64_t t0 = MonotonicNanos();
    c.noalias() = a * b;
    int64_t t1 = MonotonicNanos();
    double secs = std::max(double(t1 - t0) / 1e9, 1e-9);
    best = std::max(best, 2.0 * double(n) * double(n) * double(n) / secs / 1e9);
  }
  // Keep the product observable so the compiler cannot drop it.
  volatile float sink = c(0, 0);
  (void)sink;
  if (threads > 0) Eigen::setNbThreads(old);
  return best;
}

std::unique_ptr<Stage> MakeDoctorStage() { return std::make_unique<DoctorStage>(); }

}  // namespace wla3::stages
