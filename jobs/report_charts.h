// Internals of the experiment report (jobs/report.cpp): HTML escaping, number formatting, a small inline-SVG
// chart renderer (log or linear axes, lines, bands, markers), the grouped view of results.json and the charts
// drawn from it.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace haze::report {

// Escapes &, <, >, " and ' so any text is safe in element content and in quoted attributes.
std::string EscapeHtml(std::string_view text);

// Short human form: "1.23e-03", "0.5", "12.3"; "–" for non-finite values.
std::string FormatNumber(double value);

// A distinct colour for the i-th method (Tableau 10, repeating).
std::string SeriesColor(size_t index);

enum class Marker { kNone, kCircle, kSquare, kTriangle, kDiamond, kCross };

// A marker shape per index, skipping kNone.
Marker MarkerForIndex(size_t index);

struct ChartPoint {
  double x = 0, y = 0;
  bool never = false;  // y unknown because never reached: drawn on the "never" strip above the plot
};

struct ChartSeries {
  std::string label, color;
  std::vector<ChartPoint> points;
  std::vector<ChartPoint> band_lo, band_hi;  // optional min..max band drawn under the line (same length)
  bool line = true;
  bool dashed = false;
  Marker marker = Marker::kNone;
  bool in_legend = true;
};

struct LegendEntry {
  std::string label, color;
  Marker marker = Marker::kNone;
  bool line = false, dashed = false;
};

struct ChartSpec {
  std::string id;                           // unique in the document
  std::string kind;                         // data-chart attribute, e.g. "error-vs-time"
  std::map<std::string, std::string> data;  // further data-* attributes
  std::string title, x_label, y_label;
  bool log_x = true, log_y = true;
  std::vector<ChartSeries> series;
  std::vector<std::pair<double, std::string>> y_guides;  // dashed horizontal lines (e.g. thresholds)
  std::vector<LegendEntry> legend;                       // empty: one entry per series with in_legend
  std::vector<double> x_include, y_include;              // values the axes must cover besides the data
};

// The chart as an <svg class="chart" data-chart=kind ...> element. Points that cannot be drawn (not
// finite, or <= 0 on a log axis) are skipped and counted in a note, so no coordinate is ever NaN.
std::string RenderChart(const ChartSpec& spec);

// ---- The results, grouped for display: blocks (scene x scene-sweep point) of variants (method x
// method-sweep point), each variant holding its jobs (one per seed). Access is lenient because
// results.json may be partial, and non-finite numbers are written as null (read back as NaN).

const nlohmann::json* Find(const nlohmann::json& j, const std::string& key);
double Num(const nlohmann::json& j, const std::string& key);                 // NaN unless a number
std::string Str(const nlohmann::json& j, const std::string& key);            // "" when absent or null
const nlohmann::json& Obj(const nlohmann::json& j, const std::string& key);  // {} unless an object
const nlohmann::json& Arr(const nlohmann::json& j, const std::string& key);  // [] unless an array
std::string SweepLabel(const nlohmann::json& sweep);                         // "albedo=0.95 g=0"
double FinalMetric(const nlohmann::json& job, const std::string& layer, const std::string& key);

struct Variant {
  std::string key, label, method;
  nlohmann::json method_sweep;
  std::vector<const nlohmann::json*> jobs;
  const nlohmann::json* group = nullptr;
  size_t color = 0;
  double GroupMetric(const std::string& layer, const std::string& metric) const;  // NaN without a group
  int GroupSeeds(const std::string& layer) const;  // seeds behind the group metrics, 0 without them
};

struct Block {
  std::string scene, label, anchor;
  nlohmann::json scene_sweep;
  std::vector<Variant> variants;
  const nlohmann::json* reference = nullptr;
};

struct Results {
  std::filesystem::path dir;
  nlohmann::json root;
  std::vector<Block> blocks;
  std::vector<std::string> layers;  // metric layers
  std::vector<double> thresholds;
  double epsilon = 1e-2;  // metrics.epsilon of the manifest: relMSE and error-map regulariser
  int chart_count = 0;
  std::string NextId() { return "chart-" + std::to_string(++chart_count); }
  // The layer of single-number summaries: "color" (time_to_error is measured on it) when it is a metric
  // layer, else the first one.
  const std::string& Primary() const {
    for (const std::string& l : layers)
      if (l == "color") return l;
    return layers.front();
  }
};

// Log-log relMSE over render time for one metric layer, one line per variant (a min..max band over seeds
// plus the mean when there are several).
std::string ErrorVsTimeChart(Results& r, const Block& b, const std::string& layer);

// Bias floor against the time to reach each relMSE threshold, one colour per variant.
std::string SpeedVsAccuracyChart(Results& r, const Block& b);

// Final relMSE (and bias² when known) against each numeric method-sweep axis with two or more values.
std::vector<std::string> MethodAxisCharts(Results& r, const Block& b);

}  // namespace haze::report
