#include "wla3/http/prometheus.h"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "wla3/common/check.h"

namespace wla3::http {
namespace {

bool ValidName(std::string_view name, bool colon_allowed) {
  if (name.empty()) return false;
  for (size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    const bool alpha =
        (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || (colon_allowed && c == ':');
    if (!alpha && !(i > 0 && c >= '0' && c <= '9')) return false;
  }
  return true;
}

// HELP text escapes backslash and newline; label values also escape the double quote.
void AppendEscaped(std::string& out, std::string_view text, bool quote) {
  for (char c : text) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '\n') {
      out += "\\n";
    } else if (quote && c == '"') {
      out += "\\\"";
    } else {
      out += c;
    }
  }
}

}  // namespace

std::string FormatSampleValue(double value) {
  if (std::isnan(value)) return "NaN";
  if (std::isinf(value)) return value > 0 ? "+Inf" : "-Inf";
  // Whole numbers (counts) as integers; everything else as the shortest text that reads
  // back as the same double.
  if (value == std::trunc(value) && std::fabs(value) < 9007199254740992.0)
    return std::to_string(int64_t(value));
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, value);
  return std::string(buf, ec == std::errc() ? end : buf);
}

PrometheusText& PrometheusText::Family(std::string_view name, std::string_view type,
                                       std::string_view help) {
  WLA3_CHECK(ValidName(name, true)) << "PrometheusText: metric name '" << name << "'";
  WLA3_CHECK(type == "counter" || type == "gauge" || type == "histogram" || type == "untyped")
      << "PrometheusText: type '" << type << "'";
  WLA3_CHECK(std::find(written_.begin(), written_.end(), name) == written_.end())
      << "PrometheusText: family '" << name << "' written twice";
  written_.emplace_back(name);
  name_ = name;
  type_ = type;
  out_ += "# HELP ";
  out_ += name;
  out_ += ' ';
  AppendEscaped(out_, help, false);
  out_ += "\n# TYPE ";
  out_ += name;
  out_ += ' ';
  out_ += type;
  out_ += '\n';
  return *this;
}

void PrometheusText::Line(std::string_view suffix, const Labels& labels, double value,
                          const std::pair<std::string, std::string>* extra) {
  out_ += name_;
  out_ += suffix;
  if (!labels.empty() || extra) {
    out_ += '{';
    bool first = true;
    const auto label = [&](const std::pair<std::string, std::string>& l) {
      WLA3_CHECK(ValidName(l.first, false) && l.first.rfind("__", 0) != 0)
          << "PrometheusText: label name '" << l.first << "'";
      if (!first) out_ += ',';
      first = false;
      out_ += l.first;
      out_ += "=\"";
      AppendEscaped(out_, l.second, true);
      out_ += '"';
    };
    for (const auto& l : labels) label(l);
    if (extra) label(*extra);
    out_ += '}';
  }
  out_ += ' ';
  out_ += FormatSampleValue(value);
  out_ += '\n';
}

PrometheusText& PrometheusText::Sample(const Labels& labels, double value) {
  WLA3_CHECK(!name_.empty() && type_ != "histogram")
      << "PrometheusText: Sample outside a counter, gauge or untyped family";
  Line("", labels, value);
  return *this;
}

PrometheusText& PrometheusText::Histogram(const Labels& labels, const wla3::Histogram& h) {
  WLA3_CHECK(type_ == "histogram") << "PrometheusText: Histogram outside a histogram family";
  for (const auto& l : labels) WLA3_CHECK(l.first != "le") << "PrometheusText: label 'le'";
  uint64_t cumulative = 0;
  for (size_t i = 0; i <= h.upper_bounds().size(); ++i) {
    cumulative += h.counts()[i];
    const std::pair<std::string, std::string> le{
        "le", i < h.upper_bounds().size() ? FormatSampleValue(h.upper_bounds()[i]) : "+Inf"};
    Line("_bucket", labels, double(cumulative), &le);
  }
  Line("_sum", labels, h.sum());
  Line("_count", labels, double(h.count()));
  return *this;
}

}  // namespace wla3::http
