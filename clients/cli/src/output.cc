#include "wla3/cli/output.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <iomanip>
#include <sstream>

namespace wla3::cli {

std::string FormatNumber(double x) {
  if (!std::isfinite(x)) return std::isnan(x) ? "nan" : (x > 0 ? "inf" : "-inf");
  if (x == std::trunc(x) && std::fabs(x) < 1e15) return std::to_string(int64_t(x));
  std::ostringstream s;
  s << std::setprecision(4) << x;
  return s.str();
}

std::string FitToWidth(const std::string& line, int columns) {
  if (columns <= 3 || int(line.size()) <= columns) return line;
  return line.substr(0, size_t(columns - 3)) + "...";
}

int ExitCodeFor(const Status& s) {
  switch (s.code()) {
    case Code::kOk:
      return kExitOk;
    case Code::kUnavailable:
    case Code::kTimeout:
      return kExitUnavailable;
    case Code::kInternal:
      return kExitInternal;
    default:
      return kExitRefused;
  }
}

std::string RenderTable(const std::vector<std::string>& header,
                        const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> w(header.size(), 0);
  for (size_t i = 0; i < header.size(); ++i) w[i] = header[i].size();
  for (const auto& r : rows)
    for (size_t i = 0; i < r.size() && i < w.size(); ++i) w[i] = std::max(w[i], r[i].size());
  std::ostringstream o;
  auto line = [&](const std::vector<std::string>& cells) {
    std::string l;
    for (size_t i = 0; i < w.size(); ++i) {
      std::string c = i < cells.size() ? cells[i] : "";
      l += c;
      if (i + 1 < w.size()) l += std::string(w[i] - c.size() + 2, ' ');
    }
    while (!l.empty() && l.back() == ' ') l.pop_back();
    o << l << "\n";
  };
  std::vector<std::string> upper;
  for (auto h : header) {
    std::transform(h.begin(), h.end(), h.begin(), [](unsigned char c) { return std::toupper(c); });
    upper.push_back(h);
  }
  line(upper);
  for (const auto& r : rows) line(r);
  return o.str();
}

std::string ProgressBar(int64_t done, int64_t total, int width) {
  int filled = total > 0 ? int(std::clamp<double>(double(done) / double(total), 0, 1) * width) : 0;
  return "[" + std::string(size_t(filled), '#') + std::string(size_t(width - filled), '-') + "]";
}

}  // namespace wla3::cli
