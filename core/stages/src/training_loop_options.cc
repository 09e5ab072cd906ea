// TrainingLoop's options and its checkpointed state (training_loop.h): the sample seed,
// the parsers of the schedule and overlap names, Validate, the learning rate at a step,
// and TrainingLoopState's text form, which checkpoints carry. The loop itself is
// training_loop.cc's.
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "wla3/common/check.h"
#include "wla3/common/hash.h"
#include "wla3/stages/training_loop.h"

namespace wla3::stages {

uint64_t SampleSeed(uint64_t seed, int64_t step, int64_t index) {
  const uint64_t words[3] = {seed, static_cast<uint64_t>(step), static_cast<uint64_t>(index)};
  return Hash64(words, sizeof(words), 0x5a3b1e);
}

ExchangeOverlap ParseExchangeOverlap(const std::string& text) {
  if (text == "on") return ExchangeOverlap::kOn;
  if (text == "off") return ExchangeOverlap::kOff;
  WLA3_CHECK(text == "auto") << "overlap_exchange \"" << text << "\" is not auto, on or off";
  return ExchangeOverlap::kAuto;
}

LearningRateSchedule ParseLearningRateSchedule(const std::string& text) {
  if (text == "cosine") return LearningRateSchedule::kCosine;
  WLA3_CHECK(text == "constant") << "lr_schedule \"" << text << "\" is not constant or cosine";
  return LearningRateSchedule::kConstant;
}

nn::WarmupCosineOptions TrainingLoopOptions::CosineOptions() const {
  return {.peak_lr = learning_rate,
          .min_lr = min_learning_rate,
          .warmup_steps = warmup_steps,
          .total_steps = steps};
}

float TrainingLoopOptions::LearningRateAt(int64_t step) const {
  if (schedule == LearningRateSchedule::kConstant) return learning_rate;
  return nn::WarmupCosineSchedule(CosineOptions()).At(step);
}

Status TrainingLoopOptions::Validate() const {
  if (steps < 1) return Status::InvalidArgument("TrainingLoopOptions::steps must be >= 1");
  if (global_batch < 1)
    return Status::InvalidArgument("TrainingLoopOptions::global_batch must be >= 1");
  if (!(ema_rho >= 0.0f && ema_rho < 1.0f)) {
    return Status::InvalidArgument("TrainingLoopOptions::ema_rho must be in [0, 1)");
  }
  if (hash_every < 1)
    return Status::InvalidArgument("TrainingLoopOptions::hash_every must be >= 1");
  if (max_skipped_steps < 0)
    return Status::InvalidArgument("TrainingLoopOptions::max_skipped_steps must be >= 0");
  if (bucket_floats < 1)
    return Status::InvalidArgument("TrainingLoopOptions::bucket_floats must be >= 1");
  if (timeout_ms <= 0 || form_timeout_ms <= 0) {
    return Status::InvalidArgument(
        "TrainingLoopOptions::timeout_ms and form_timeout_ms must be > 0");
  }
  if (!(learning_rate > 0.0f)) {
    return Status::InvalidArgument("TrainingLoopOptions::learning_rate must be > 0");
  }
  std::string error;
  if (schedule == LearningRateSchedule::kCosine) {
    // Stricter than the schedule's own rule: a warm-up that fills every step never anneals.
    if (warmup_steps < 0 || warmup_steps >= steps) {
      return Status::InvalidArgument("warmup_steps " + std::to_string(warmup_steps) +
                                     " must be in [0, steps " + std::to_string(steps) + ")");
    }
    if (!CosineOptions().IsValid(&error)) {
      return Status::InvalidArgument("lr_schedule cosine (learning_rate, min_learning_rate): " +
                                     error);
    }
  }
  if (!adamw.IsValid(&error)) return Status::InvalidArgument(error);
  return membership.Validate();
}

namespace {

constexpr char kLoopStateVersion[] = "wla3.loop/1";

// The value of "key=value" among the space-separated fields of `text`.
Expected<std::string> Field(const std::string& text, const std::string& key) {
  std::istringstream in(text);
  std::string word;
  while (in >> word) {
    if (word.compare(0, key.size() + 1, key + "=") == 0) return word.substr(key.size() + 1);
  }
  return Status::InvalidArgument("training loop state: no " + key + "= field in \"" +
                                 text.substr(0, 200) + "\"");
}

Expected<int64_t> ParseCount(const std::string& text, const std::string& key) {
  WLA3_ASSIGN_OR_RETURN(std::string v, Field(text, key));
  char* end = nullptr;
  errno = 0;
  const long long x = std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || errno != 0 || x < 0) {
    return Status::InvalidArgument("training loop state: " + key + "=" + v + " is not a count");
  }
  return static_cast<int64_t>(x);
}

// Comma-separated items of a field ("" for none).
Expected<std::vector<std::string>> ParseList(const std::string& text, const std::string& key) {
  WLA3_ASSIGN_OR_RETURN(std::string v, Field(text, key));
  std::vector<std::string> out;
  if (v.empty()) return out;
  size_t start = 0;
  while (true) {
    const size_t comma = v.find(',', start);
    out.push_back(v.substr(start, comma - start));
    if (comma == std::string::npos) return out;
    start = comma + 1;
  }
}

}  // namespace

std::string TrainingLoopState::Encode() const {
  std::ostringstream out;
  out << kLoopStateVersion << " step=" << step << " skipped=" << skipped_steps << " ema=";
  char buf[64];
  for (size_t b = 0; b < ema.size(); ++b) {
    std::snprintf(buf, sizeof(buf), "%a", static_cast<double>(ema[b]));
    out << (b ? "," : "") << buf;
  }
  out << " valid=";
  for (size_t b = 0; b < ema_valid.size(); ++b) out << (b ? "," : "") << (ema_valid[b] ? 1 : 0);
  return out.str();
}

Expected<TrainingLoopState> TrainingLoopState::Decode(const std::string& text) {
  std::istringstream in(text);
  std::string version;
  in >> version;
  if (version != kLoopStateVersion) {
    return Status::InvalidArgument("training loop state: version \"" + version.substr(0, 40) +
                                   "\", this build reads " + kLoopStateVersion);
  }
  TrainingLoopState s;
  WLA3_ASSIGN_OR_RETURN(s.step, ParseCount(text, "step"));
  WLA3_ASSIGN_OR_RETURN(s.skipped_steps, ParseCount(text, "skipped"));
  WLA3_ASSIGN_OR_RETURN(std::vector<std::string> ema, ParseList(text, "ema"));
  WLA3_ASSIGN_OR_RETURN(std::vector<std::string> valid, ParseList(text, "valid"));
  if (ema.size() != valid.size()) {
    return Status::InvalidArgument("training loop state: " + std::to_string(ema.size()) +
                                   " ema values but " + std::to_string(valid.size()) +
                                   " valid flags");
  }
  for (size_t b = 0; b < ema.size(); ++b) {
    char* end = nullptr;
    const float m = std::strtof(ema[b].c_str(), &end);
    if (ema[b].empty() || *end != '\0') {
      return Status::InvalidArgument("training loop state: ema value " + std::to_string(b) + " \"" +
                                     ema[b].substr(0, 40) + "\" is not a number");
    }
    if (valid[b] != "0" && valid[b] != "1") {
      return Status::InvalidArgument("training loop state: valid flag " + std::to_string(b) +
                                     " \"" + valid[b].substr(0, 40) + "\" is not 0 or 1");
    }
    s.ema.push_back(m);
    s.ema_valid.push_back(valid[b] == "1");
  }
  return s;
}

}  // namespace wla3::stages
