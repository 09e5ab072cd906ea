// `wla3 plot JOB --out DIR`: a job's metric history drawn as labelled PNG curves, one
// image per stage, through gnuplot (docs/cli.md). The rows are the ones `wla3 metrics`
// shows; each stage also leaves its data (.dat) and gnuplot script (.gp) beside the PNG,
// so a figure can be restyled without the coordinator.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "wla3/cli/cli.h"
#include "wla3/common/child_process.h"

namespace wla3::cli {
namespace {

using json = nlohmann::ordered_json;

bool StartsWith(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }
bool EndsWith(const std::string& s, const std::string& x) {
  return s.size() >= x.size() && s.compare(s.size() - x.size(), x.size(), x) == 0;
}

// Gnuplot strings are single-quoted here; a name never needs a quote.
std::string Quote(std::string s) {
  for (char& c : s)
    if (c == '\'') c = '"';
  return "'" + s + "'";
}

// The rows' values of one metric, NaN where a row lacks it or it is not a number.
std::vector<double> Column(const json& rows, const std::string& key) {
  std::vector<double> v;
  for (const json& r : rows) {
    const json& m = r["metrics"];
    v.push_back(m.contains(key) && m[key].is_number() && !m[key].is_boolean() ? m[key].get<double>()
                                                                              : NAN);
  }
  return v;
}

// Debiased exponential moving average over the finite values (TensorBoard's smoothing):
// s_i = (w s_{i-1} + (1 - w) x_i), divided by 1 - w^k after k values.
std::vector<double> Smooth(const std::vector<double>& x, double w) {
  std::vector<double> out(x.size(), NAN);
  double s = 0, norm = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i])) continue;
    s = w * s + (1 - w) * x[i];
    norm = w * norm + (1 - w);
    out[i] = s / norm;
  }
  return out;
}

// Positive values spanning more than a factor 20: a log axis shows them.
bool WantsLogScale(const std::vector<std::vector<double>>& columns) {
  double lo = INFINITY, hi = 0;
  for (const auto& c : columns)
    for (double v : c) {
      if (!std::isfinite(v)) continue;
      if (v <= 0) return false;
      lo = std::min(lo, v), hi = std::max(hi, v);
    }
  return std::isfinite(lo) && hi > 20 * lo;
}

}  // namespace

std::vector<PlotPanel> PlanPlotPanels(const std::vector<std::string>& metrics) {
  std::vector<PlotPanel> panels;
  std::set<std::string> used;
  auto add = [&](PlotPanel p, auto pick) {
    for (const std::string& k : metrics)
      if (!used.count(k) && pick(k)) p.metrics.push_back(k);
    if (p.metrics.empty()) return;
    used.insert(p.metrics.begin(), p.metrics.end());
    panels.push_back(std::move(p));
  };
  // Bookkeeping, not a curve: world size and generation change in steps (they are
  // plotted on their own), "skipped" is a flag.
  for (const char* k : {"skipped", "time_ms"}) used.insert(k);
  add({"losses", "loss", true, {}}, [](const std::string& k) { return StartsWith(k, "loss"); });
  add({"EMA normalisers", "EMA of the branch loss", false, {}},
      [](const std::string& k) { return StartsWith(k, "ema_"); });
  add({"learning rate", "learning rate", false, {}},
      [](const std::string& k) { return k == "lr"; });
  add({"gradient norm", "global L2 norm", true, {}},
      [](const std::string& k) { return k == "grad_norm"; });
  add({"time per step", "ms", true, {}},
      [](const std::string& k) { return EndsWith(k, "_ms"); });
  add({"throughput", "per second", false, {}},
      [](const std::string& k) { return EndsWith(k, "_per_s"); });
  add({"membership", "ranks", false, {}},
      [](const std::string& k) { return k == "world" || k == "generation"; });
  for (const std::string& k : metrics)
    if (!used.count(k)) add({k, EndsWith(k, "_s") ? "s" : "", false, {}},
                            [&](const std::string& m) { return m == k; });
  return panels;
}

namespace {

// The panels worth drawing for one stage's rows: an EMA normaliser only beside its
// branch's loss (a branch the model does not have keeps its initial 0), and no panel
// whose metrics never change; those are named in `constant` ("k=v, ...") instead.
std::vector<PlotPanel> VaryingPanels(const json& rows, const std::vector<std::string>& keys,
                                     const std::set<std::string>& key_set, std::string* constant) {
  std::vector<PlotPanel> panels;
  for (PlotPanel p : PlanPlotPanels(keys)) {
    std::vector<std::string> kept;
    for (const std::string& k : p.metrics)
      if (!StartsWith(k, "ema_") || key_set.count("loss_" + k.substr(4))) kept.push_back(k);
    p.metrics = kept;
    bool varies = false;
    for (const std::string& k : p.metrics) {
      const std::vector<double> v = Column(rows, k);
      for (double x : v) varies |= std::isfinite(x) && x != v.front();
    }
    if (varies) {
      panels.push_back(std::move(p));
      continue;
    }
    for (const std::string& k : p.metrics) {
      const json& last = rows.back()["metrics"];
      *constant += (constant->empty() ? "" : ", ") + k + "=" +
                   (last.contains(k) ? last[k].dump() : std::string("-"));
    }
  }
  return panels;
}

// The gnuplot script that draws `panels` from <base>.dat into <base>.png: a grid of up
// to two columns, each metric's raw curve faint and its smoothed one bold, a log axis
// where a panel asks for one and its values span a factor 20.
std::string PlotScript(const std::string& job_id, const json& st, const std::string& base,
                       const std::vector<PlotPanel>& panels,
                       const std::vector<std::vector<double>>& raw,
                       const std::map<std::string, int>& column_of, size_t row_count) {
  const int cols = panels.size() > 1 ? 2 : 1;
  const int panel_rows = static_cast<int>((panels.size() + cols - 1) / cols);
  const std::string unit = st.value("unit", std::string()).empty()
                               ? std::string("step")
                               : st.value("unit", std::string());
  std::ostringstream gp;
  gp << "set terminal pngcairo noenhanced size " << 560 * cols << "," << 60 + 300 * panel_rows
     << " font 'sans,9'\n"
     << "set output " << Quote(base + ".png") << "\n"
     << "set datafile missing 'nan'\n"
     << "set key top right font ',8' noautotitle opaque\n"
     << "set grid lc rgb '#dddddd'\n"
     << "set multiplot layout " << panel_rows << "," << cols << " title "
     << Quote(job_id + "  stage " + std::to_string(st.value("index", 0)) + " " +
              st.value("name", std::string("stage")) + " (" + st.value("kind", std::string()) +
              ", " + st.value("state", std::string()) + "): " + std::to_string(row_count) + " of " +
              std::to_string(st.value("rows_kept", int64_t{0})) +
              " kept rows; thin lines raw, thick smoothed (EMA 0.9)")
     << " font ',11'\n";
  for (const PlotPanel& p : panels) {
    std::vector<std::vector<double>> cs;
    for (const std::string& k : p.metrics) cs.push_back(raw[(column_of.at(k) - 2) / 2]);
    const bool log = p.log_candidate && WantsLogScale(cs);
    gp << (log ? "set logscale y\n" : "unset logscale y\n") << "set title " << Quote(p.title)
       << "\nset xlabel " << Quote(unit) << "\nset ylabel "
       << Quote(p.ylabel + (log ? " (log scale)" : "")) << "\nplot ";
    // The raw curve in the smoothed one's colour, mostly transparent.
    static const char* kColours[] = {"1f77b4", "d62728", "2ca02c", "9467bd",
                                     "ff7f0e", "8c564b", "e377c2", "17becf"};
    for (size_t i = 0; i < p.metrics.size(); ++i) {
      const int c = column_of.at(p.metrics[i]);
      const std::string colour = kColours[i % 8];
      gp << (i ? ", " : "") << Quote(base + ".dat") << " using 1:" << c
         << " with lines lw 1 lc rgb '#B0" << colour << "' notitle, '' using 1:" << c + 1
         << " with lines lw 2 lc rgb '#" << colour << "' title " << Quote(p.metrics[i]);
    }
    gp << "\n";
  }
  gp << "unset multiplot\n";
  return gp.str();
}

}  // namespace

int Cli::Plot(const std::string& job_id, const std::string& stage, const std::string& out_dir,
              int limit) {
  const std::string gnuplot = FindOnPath("gnuplot");
  if (gnuplot.empty()) {
    err_ << "wla3: plot draws with gnuplot, which is not on PATH (Debian: apt-get install "
            "gnuplot-nox)\n";
    return kExitInternal;
  }
  std::string text;
  int code = 0;
  if (!FetchMetrics(job_id, stage, limit, &text, &code)) return code;
  const json body = json::parse(text);
  const json& stages = body["stages"];
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    err_ << "wla3: cannot create " << out_dir << ": " << ec.message() << "\n";
    return kExitInternal;
  }
  int drawn = 0;
  for (const json& st : stages) {
    const json& rows = st["rows"];
    const std::string name = st.value("name", std::string("stage"));
    const std::string base = out_dir + "/" + std::to_string(st.value("index", 0)) + "-" + name;
    if (rows.size() < 2) {
      out_ << base << ".png: not drawn, " << rows.size() << " row(s) reported so far\n";
      continue;
    }
    std::set<std::string> key_set;
    for (const json& r : rows)
      for (auto it = r["metrics"].begin(); it != r["metrics"].end(); ++it)
        if (it->is_number() && !it->is_boolean()) key_set.insert(it.key());
    const std::vector<std::string> keys(key_set.begin(), key_set.end());
    std::string constant;
    const std::vector<PlotPanel> panels = VaryingPanels(rows, keys, key_set, &constant);
    if (panels.empty()) {
      out_ << base << ".png: not drawn, no numeric metric\n";
      continue;
    }
    // Columns: step, then per metric its raw value and its smoothed one.
    std::map<std::string, int> column_of;
    std::vector<std::vector<double>> raw, smooth;
    for (const PlotPanel& p : panels)
      for (const std::string& k : p.metrics) {
        column_of[k] = 2 + 2 * static_cast<int>(raw.size());
        raw.push_back(Column(rows, k));
        smooth.push_back(Smooth(raw.back(), 0.9));
      }
    {
      std::ofstream dat(base + ".dat");
      dat << "# step";
      for (const PlotPanel& p : panels)
        for (const std::string& k : p.metrics) dat << " " << k << " " << k << "_smoothed";
      dat << "\n";
      for (size_t i = 0; i < rows.size(); ++i) {
        dat << rows[i].value("step", int64_t{0});
        for (size_t c = 0; c < raw.size(); ++c) {
          char buf[64];
          std::snprintf(buf, sizeof buf, " %.9g %.9g", raw[c][i], smooth[c][i]);
          dat << buf;
        }
        dat << "\n";
      }
      if (!dat) {
        err_ << "wla3: cannot write " << base << ".dat\n";
        return kExitInternal;
      }
    }
    const std::string gp = PlotScript(job_id, st, base, panels, raw, column_of, rows.size());
    {
      std::ofstream script(base + ".gp");
      script << gp;
      if (!script) {
        err_ << "wla3: cannot write " << base << ".gp\n";
        return kExitInternal;
      }
    }
    std::filesystem::remove(base + ".png", ec);
    const wla3::Status drawn_ok =
        RunToCompletion(gnuplot, {base + ".gp"}, base + ".gnuplot.log", 60000);
    if (!drawn_ok.ok() || !std::filesystem::exists(base + ".png")) {
      err_ << "wla3: drawing " << base << ".png: "
           << (drawn_ok.ok() ? std::string("gnuplot exited 0 without drawing it")
                             : drawn_ok.message())
           << "\n";
      return kExitInternal;
    }
    std::string titles;
    for (const PlotPanel& p : panels) titles += (titles.empty() ? "" : ", ") + p.title;
    out_ << base << ".png: " << rows.size() << " rows; " << titles
         << (constant.empty() ? "" : "; constant: " + constant) << "\n";
    ++drawn;
  }
  if (drawn == 0) {
    err_ << "wla3: nothing to draw for " << job_id << " yet\n";
    return kExitRefused;
  }
  return kExitOk;
}

}  // namespace wla3::cli
