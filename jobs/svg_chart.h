// A small inline-SVG chart renderer for the experiment report (jobs/report.cpp): log or linear axes,
// lines, bands, markers, a legend; with the HTML escaping and number formatting it needs.
#pragma once

#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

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

}  // namespace haze::report
