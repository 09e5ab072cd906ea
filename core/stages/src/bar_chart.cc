#include "bar_chart.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "child_process.h"
#include "wla3/stages/stage.h"

namespace wla3::stages {
namespace {

// Names go into a whitespace-separated table and into single-quoted gnuplot strings.
std::string Word(std::string s) {
  for (char& c : s)
    if (c == ' ' || c == '\t') c = '_';
    else if (c == '\'') c = '"';
  return s.empty() ? "-" : s;
}
std::string Quoted(std::string s) {
  for (char& c : s)
    if (c == '\'') c = '"';
  return "'" + s + "'";
}

}  // namespace

Status WriteBarChart(const BarChart& c, const std::string& path) {
  if (c.values.size() != c.groups.size() || c.series.empty())
    return Status::InvalidArgument("bar chart: " + std::to_string(c.values.size()) +
                                   " rows of values for " + std::to_string(c.groups.size()) +
                                   " groups, " + std::to_string(c.series.size()) + " series");
  for (const auto& row : c.values)
    if (row.size() != c.series.size())
      return Status::InvalidArgument("bar chart: a row of values does not match the series");
  const std::string gnuplot = FindOnPath("gnuplot");
  if (gnuplot.empty())
    return Status::Unavailable("charts are drawn with gnuplot, which is not on PATH (Debian: "
                               "apt-get install gnuplot-nox)");
  const std::string stem = path.substr(0, path.rfind('.'));
  std::ostringstream dat;
  dat << "group";
  for (const std::string& s : c.series) dat << " " << Word(s);
  dat << "\n";
  for (size_t g = 0; g < c.groups.size(); ++g) {
    dat << Word(c.groups[g]);
    for (double v : c.values[g]) {
      char buf[32];
      std::snprintf(buf, sizeof buf, " %.4g", v);
      dat << (std::isfinite(v) ? std::string(buf) : std::string(" -"));
    }
    dat << "\n";
  }
  WLA3_RETURN_IF_ERROR(WriteFileAtomic(stem + ".dat", dat.str()));
  const int n = static_cast<int>(c.series.size());
  const size_t groups = c.groups.size();
  std::ostringstream gp;
  gp << "set terminal pngcairo noenhanced size " << std::max<size_t>(480, 120 + 40 * n * groups)
     << ",420 font 'sans,9'\n"
     << "set output " << Quoted(path) << "\n"
     << "set datafile missing '-'\n"
     << "set title " << Quoted(c.title) << " font ',11'\n"
     << "set ylabel " << Quoted(c.ylabel) << "\n"
     << "set yrange [0:" << c.ymax * 1.15 << "]\n"
     << "set grid ytics lc rgb '#dddddd'\nset key top left horizontal\n"
     << "set style data histograms\nset style histogram clustered gap 1\n"
     << "set style fill solid 0.85 border -1\nset boxwidth 0.9\n"
     << "set xrange [-0.6:" << groups - 0.4 << "]\n"
     << "plot for [i=2:" << n + 1 << "] " << Quoted(stem + ".dat")
     << " using i:xtic(1) title columnheader(i), \\\n"
     // A value over each bar: row 0 of the file is the header, so data row r is $0 - 1;
     // bar i of a cluster of n sits (i - (n - 1) / 2) / (n + gap) from its centre.
     << "     for [i=2:" << n + 1 << "] '' using ($0 - 1 + (i - 2 - " << (n - 1) / 2.0 << ") / "
     << n + 1 << ".0):(column(i) + " << c.ymax * 0.03 << "):(sprintf('%." << c.label_decimals
     << "f', column(i))) with labels font ',7' notitle\n";
  WLA3_RETURN_IF_ERROR(WriteFileAtomic(stem + ".gp", gp.str()));
  std::error_code ec;
  std::filesystem::remove(path, ec);
  WLA3_RETURN_IF_ERROR(
      RunToCompletion(gnuplot, {stem + ".gp"}, stem + ".gnuplot.log", 60000).WithContext(path));
  if (!std::filesystem::exists(path))
    return Status::Internal("gnuplot exited 0 without drawing " + path);
  return Status::Ok();
}

}  // namespace wla3::stages
