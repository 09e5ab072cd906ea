#include "wla3/http/prometheus.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace wla3::http {
namespace {

TEST(PrometheusText, WritesHelpTypeAndLabelledSamples) {
  PrometheusText out;
  out.Family("wla3_jobs", "gauge", "Jobs by state.");
  out.Sample({{"state", "running"}}, 2);
  out.Sample({{"state", "failed"}}, 0);
  out.Family("wla3_requests_total", "counter", "Requests.");
  out.Sample({}, 1.5);
  EXPECT_EQ(out.Take(),
            "# HELP wla3_jobs Jobs by state.\n"
            "# TYPE wla3_jobs gauge\n"
            "wla3_jobs{state=\"running\"} 2\n"
            "wla3_jobs{state=\"failed\"} 0\n"
            "# HELP wla3_requests_total Requests.\n"
            "# TYPE wla3_requests_total counter\n"
            "wla3_requests_total 1.5\n");
}

TEST(PrometheusText, EscapesLabelValuesAndHelpAsTheFormatRequires) {
  PrometheusText out;
  out.Family("m", "gauge", "a \\ b\nc \"q\"");
  out.Sample({{"name", "say \"hi\"\\\nbye"}}, 1);
  // HELP escapes backslash and newline only; label values also the double quote.
  EXPECT_EQ(out.Take(),
            "# HELP m a \\\\ b\\nc \"q\"\n# TYPE m gauge\n"
            "m{name=\"say \\\"hi\\\"\\\\\\nbye\"} 1\n");
}

TEST(PrometheusText, WritesAHistogramAsCumulativeBucketsWithSumAndCount) {
  wla3::Histogram h({1, 2.5});
  for (double v : {0.5, 2.0, 2.0, 9.0}) h.Observe(v);
  PrometheusText out;
  out.Family("lat_ms", "histogram", "Latency.");
  out.Histogram({{"robot", "r1"}}, h);
  EXPECT_EQ(out.Take(),
            "# HELP lat_ms Latency.\n# TYPE lat_ms histogram\n"
            "lat_ms_bucket{robot=\"r1\",le=\"1\"} 1\n"
            "lat_ms_bucket{robot=\"r1\",le=\"2.5\"} 3\n"
            "lat_ms_bucket{robot=\"r1\",le=\"+Inf\"} 4\n"
            "lat_ms_sum{robot=\"r1\"} 13.5\n"
            "lat_ms_count{robot=\"r1\"} 4\n");
}

TEST(FormatSampleValue, WritesTheShortestRoundTripAndTheFormatsSpecialValues) {
  EXPECT_EQ(FormatSampleValue(0.1), "0.1");
  EXPECT_EQ(FormatSampleValue(2000000), "2000000");
  EXPECT_EQ(FormatSampleValue(1e-5), "1e-05");
  EXPECT_EQ(FormatSampleValue(std::nan("")), "NaN");
  EXPECT_EQ(FormatSampleValue(std::numeric_limits<double>::infinity()), "+Inf");
  EXPECT_EQ(FormatSampleValue(-std::numeric_limits<double>::infinity()), "-Inf");
}

TEST(PrometheusTextDeathTest, RefusesNamesTheFormatDoesNotAllowAndFamiliesWrittenTwice) {
  EXPECT_DEATH(PrometheusText().Family("9lives", "gauge", ""), "metric name");
  EXPECT_DEATH(PrometheusText().Family("a-b", "gauge", ""), "metric name");
  EXPECT_DEATH(PrometheusText().Family("m", "summary", ""), "type");
  EXPECT_DEATH(
      {
        PrometheusText out;
        out.Family("m", "gauge", "");
        out.Sample({{"bad-label", "x"}}, 1);
      },
      "label name");
  EXPECT_DEATH(
      {
        PrometheusText out;
        out.Family("m", "gauge", "");
        out.Family("m", "gauge", "");
      },
      "written twice");
}

}  // namespace
}  // namespace wla3::http
