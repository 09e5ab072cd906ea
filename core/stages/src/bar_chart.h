// Grouped bar charts as PNG, drawn by gnuplot (pngcairo): the eval report's success per
// task and setting, the probe table's accuracies. Each bar is labelled with its value;
// the data (<stem>.dat) and the script (<stem>.gp) stay beside the PNG so that a chart can
// be restyled offline (`gnuplot report.gp`).
#pragma once

#include <string>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::stages {

struct BarChart {
  std::string title;
  std::string ylabel;
  double ymax = 100;                  // the axis runs from 0 to a little above ymax
  std::vector<std::string> groups;    // x-axis categories (no spaces needed)
  std::vector<std::string> series;    // one bar per series in each group (the legend)
  // values[g][s]; NaN: no bar (a cell without data).
  std::vector<std::vector<double>> values;
  int label_decimals = 0;  // of the value printed over each bar
};

// Writes `path` (a .png) and its .dat and .gp beside it. Errors: InvalidArgument when
// values does not match groups x series; Unavailable without gnuplot on PATH; IoError;
// Internal when gnuplot fails or runs past 60 s.
Status WriteBarChart(const BarChart& chart, const std::string& path);

}  // namespace wla3::stages
