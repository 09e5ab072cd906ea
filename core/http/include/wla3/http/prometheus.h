// The Prometheus text exposition format (version 0.0.4), written family by family:
// "# HELP", "# TYPE", then the samples, label values escaped, histograms as cumulative
// _bucket{le=...} lines with _sum and _count.
//
//   http::PrometheusText out;
//   out.Family("wla3_jobs", "gauge", "Jobs in the store by state.");
//   out.Sample({{"state", "running"}}, 2);
//   out.Family("wla3_policy_chunk_latency_ms", "histogram", "Observation to chunk, ms.");
//   out.Histogram({}, histogram);
//   std::string body = out.Take();   // served with kPrometheusContentType
//
// Metric and label names are the program's own constants: an invalid one is a bug
// (checked). Label values may be anything (a job name, a robot id) and are escaped.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "wla3/common/histogram.h"

namespace wla3::http {

inline constexpr char kPrometheusContentType[] = "text/plain; version=0.0.4; charset=utf-8";

using Labels = std::vector<std::pair<std::string, std::string>>;

class PrometheusText {
 public:
  // Starts a family. REQUIRES: `name` matches [a-zA-Z_:][a-zA-Z0-9_:]* and was not started
  // before; `type` is counter, gauge, histogram or untyped.
  PrometheusText& Family(std::string_view name, std::string_view type, std::string_view help);
  // One sample of the current counter, gauge or untyped family.
  PrometheusText& Sample(const Labels& labels, double value);
  // One histogram of the current histogram family. REQUIRES: no label named "le".
  PrometheusText& Histogram(const Labels& labels, const wla3::Histogram& histogram);
  std::string Take() { return std::move(out_); }

 private:
  void Line(std::string_view suffix, const Labels& labels, double value,
            const std::pair<std::string, std::string>* extra = nullptr);
  std::string out_;
  std::string name_, type_;
  std::vector<std::string> written_;
};

// "1.5", "+Inf", "-Inf", "NaN": a sample value as the format writes it.
std::string FormatSampleValue(double value);

}  // namespace wla3::http
