#include "jobs/svg_chart.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace haze::report {
namespace {

// Layout in SVG user units; the element scales to the page width (viewBox).
constexpr double kWidth = 730, kPlotLeft = 72, kPlotWidth = 420, kPlotHeight = 250, kTitleHeight = 30;
constexpr double kNeverStrip = 24, kBottom = 48, kLegendLeft = kPlotLeft + kPlotWidth + 20, kRow = 16;

std::string Printf(const char* format, double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, value);
  return buf;
}

// A pixel coordinate. Callers only pass mapped finite values; the guard keeps "nan" out of the SVG
// even if a future caller does not.
std::string Px(double v) { return std::isfinite(v) ? Printf("%.1f", v) : "0"; }

struct Axis {
  bool log = true;
  double lo = 0, hi = 1;    // data range (log axes: decimal exponents)
  double from = 0, to = 1;  // pixel range
  bool integers = false;    // all data are whole numbers (e.g. an order axis): no ticks between them
  bool Valid(double v) const { return std::isfinite(v) && (!log || v > 0); }
  double Map(double v) const {
    const double u = log ? std::log10(v) : v;
    return from + (u - lo) / (hi - lo) * (to - from);
  }
};

double NiceStep(double rough) {
  const double decade = std::pow(10.0, std::floor(std::log10(rough)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * decade >= rough) return m * decade;
  return 10 * decade;
}

Axis MakeAxis(const std::vector<double>& values, bool log, double from, double to) {
  Axis axis;
  axis.log = log;
  axis.from = from;
  axis.to = to;
  double lo = INFINITY, hi = -INFINITY;
  for (double v : values) {
    if (!axis.Valid(v)) continue;
    const double u = log ? std::log10(v) : v;
    axis.integers = (lo > hi || axis.integers) && v == std::round(v);
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  if (!(lo <= hi)) lo = 0, hi = 1;  // No data: an empty decade (or unit range).
  if (log) {                        // Whole decades.
    axis.lo = std::floor(lo);
    axis.hi = std::ceil(hi);
    if (axis.hi - axis.lo < 1) axis.lo -= 1;  // A single exact decade value: show it at the top.
  } else {
    if (hi - lo < 1e-12 * std::max(1.0, std::abs(hi))) {
      const double pad = std::max(std::abs(hi) * 0.1, 0.5);
      lo -= pad, hi += pad;
    }
    const double pad = 0.06 * (hi - lo);
    axis.lo = lo - pad;
    axis.hi = hi + pad;
  }
  return axis;
}

struct Tick {
  double value;  // data units
  std::string label;
  bool major;
};

std::vector<Tick> MakeTicks(const Axis& axis) {
  std::vector<Tick> ticks;
  if (axis.log) {
    const int decades = static_cast<int>(axis.hi - axis.lo);
    const int every = std::max(1, (decades + 7) / 8);
    for (int k = static_cast<int>(axis.lo); k <= static_cast<int>(axis.hi); ++k) {
      const bool labelled = (k - static_cast<int>(axis.lo)) % every == 0;
      std::string label;
      if (labelled) {
        label = k == 0   ? "1"
                : k == 1 ? "10"
                         : "10<tspan dy=\"-6\" font-size=\"9\">" + std::to_string(k) + "</tspan>";
      }
      ticks.push_back({std::pow(10.0, k), label, true});
      if (decades <= 6 && k < static_cast<int>(axis.hi)) {
        for (int m = 2; m <= 9; ++m) ticks.push_back({m * std::pow(10.0, k), "", false});
      }
    }
    return ticks;
  }
  const double step = std::max(NiceStep((axis.hi - axis.lo) / 5), axis.integers ? 1.0 : 0.0);
  for (double k = std::ceil(axis.lo / step); k * step <= axis.hi; k += 1) {
    const double v = std::abs(k) < 0.5 ? 0.0 : k * step;  // No "-0".
    ticks.push_back({v, EscapeHtml(Printf("%.4g", v)), true});
  }
  return ticks;
}

std::string MarkerSvg(Marker marker, double x, double y, const std::string& color) {
  const std::string fill = " fill=\"" + color + "\" stroke=\"#fff\" stroke-width=\"0.8\"";
  switch (marker) {
    case Marker::kNone:
      return "";
    case Marker::kCircle:
      return "<circle cx=\"" + Px(x) + "\" cy=\"" + Px(y) + "\" r=\"4\"" + fill + ">";
    case Marker::kSquare:
      return "<rect x=\"" + Px(x - 3.6) + "\" y=\"" + Px(y - 3.6) + "\" width=\"7.2\" height=\"7.2\"" + fill +
             ">";
    case Marker::kTriangle:
      return "<path d=\"M" + Px(x) + "," + Px(y - 5) + "L" + Px(x + 4.5) + "," + Px(y + 3.5) + "L" +
             Px(x - 4.5) + "," + Px(y + 3.5) + "Z\"" + fill + ">";
    case Marker::kDiamond:
      return "<path d=\"M" + Px(x) + "," + Px(y - 5) + "L" + Px(x + 4.5) + "," + Px(y) + "L" + Px(x) + "," +
             Px(y + 5) + "L" + Px(x - 4.5) + "," + Px(y) + "Z\"" + fill + ">";
    case Marker::kCross:
      return "<path d=\"M" + Px(x - 4) + "," + Px(y - 4) + "L" + Px(x + 4) + "," + Px(y + 4) + "M" +
             Px(x - 4) + "," + Px(y + 4) + "L" + Px(x + 4) + "," + Px(y - 4) + "\" stroke=\"" + color +
             "\" stroke-width=\"2\" fill=\"none\">";
  }
  return "";
}

// Closes the element MarkerSvg opened, with a tooltip.
std::string CloseMarker(Marker marker, const std::string& tooltip) {
  static const std::array<const char*, 6> kTags = {"", "circle", "rect", "path", "path", "path"};
  return "<title>" + EscapeHtml(tooltip) + "</title></" + kTags[static_cast<int>(marker)] + ">";
}

std::string Truncate(const std::string& s, size_t n) { return s.size() <= n ? s : s.substr(0, n - 1) + "~"; }

}  // namespace

std::string EscapeHtml(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string FormatNumber(double value) {
  if (!std::isfinite(value)) return "–";
  const double a = std::abs(value);
  if (a != 0 && (a < 1e-2 || a >= 1e5)) return Printf("%.2e", value);
  return Printf("%.3g", value);
}

std::string SeriesColor(size_t index) {
  static const std::array<const char*, 10> kColors = {"#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f",
                                                      "#edc948", "#b07aa1", "#ff9da7", "#9c755f", "#bab0ac"};
  return kColors[index % kColors.size()];
}

Marker MarkerForIndex(size_t index) {
  static const std::array<Marker, 5> kShapes = {Marker::kCircle, Marker::kSquare, Marker::kTriangle,
                                                Marker::kDiamond, Marker::kCross};
  return kShapes[index % kShapes.size()];
}

std::string RenderChart(const ChartSpec& spec) {
  bool any_never = false;
  std::vector<double> xs, ys;
  for (const ChartSeries& s : spec.series) {
    for (const auto* list : {&s.points, &s.band_lo, &s.band_hi}) {
      for (const ChartPoint& p : *list) {
        xs.push_back(p.x);
        if (p.never)
          any_never = true;
        else
          ys.push_back(p.y);
      }
    }
  }
  xs.insert(xs.end(), spec.x_include.begin(), spec.x_include.end());
  ys.insert(ys.end(), spec.y_include.begin(), spec.y_include.end());
  const double top = kTitleHeight + (any_never ? kNeverStrip : 0);
  const double bottom = top + kPlotHeight;
  const Axis x = MakeAxis(xs, spec.log_x, kPlotLeft, kPlotLeft + kPlotWidth);
  const Axis y = MakeAxis(ys, spec.log_y, bottom, top);
  const double never_y = kTitleHeight + kNeverStrip / 2;

  std::vector<LegendEntry> legend = spec.legend;
  if (legend.empty()) {
    for (const ChartSeries& s : spec.series)
      if (s.in_legend) legend.push_back({s.label, s.color, s.marker, s.line, s.dashed});
  }
  const double height = std::max(bottom + kBottom + 14, kTitleHeight + kRow * (legend.size() + 1));

  std::string svg =
      "<svg class=\"chart\" id=\"" + EscapeHtml(spec.id) + "\" data-chart=\"" + EscapeHtml(spec.kind) + "\"";
  for (const auto& [key, value] : spec.data)
    svg += " data-" + EscapeHtml(key) + "=\"" + EscapeHtml(value) + "\"";
  svg += " viewBox=\"0 0 " + Px(kWidth) + " " + Px(height) + "\" width=\"" + Px(kWidth) + "\" height=\"" +
         Px(height) + "\" font-family=\"sans-serif\" font-size=\"11\" role=\"img\">";
  svg += "<title>" + EscapeHtml(spec.title) + "</title>";
  svg += "<text x=\"" + Px(kPlotLeft) + "\" y=\"18\" font-size=\"13\" font-weight=\"bold\">" +
         EscapeHtml(spec.title) + "</text>";
  svg += "<rect x=\"" + Px(kPlotLeft) + "\" y=\"" + Px(top) + "\" width=\"" + Px(kPlotWidth) +
         "\" height=\"" + Px(kPlotHeight) + "\" fill=\"#fcfcfc\" stroke=\"#999\"/>";

  // Grid and ticks.
  for (const Tick& t : MakeTicks(x)) {
    if (!x.Valid(t.value)) continue;
    const double px = x.Map(t.value);
    if (px < x.from - 0.5 || px > x.to + 0.5) continue;
    svg += "<line x1=\"" + Px(px) + "\" y1=\"" + Px(top) + "\" x2=\"" + Px(px) + "\" y2=\"" + Px(bottom) +
           "\" stroke=\"" + (t.major ? "#ddd" : "#f0f0f0") + "\"/>";
    svg += "<line x1=\"" + Px(px) + "\" y1=\"" + Px(bottom) + "\" x2=\"" + Px(px) + "\" y2=\"" +
           Px(bottom + (t.major ? 5 : 3)) + "\" stroke=\"#666\"/>";
    if (!t.label.empty())
      svg += "<text x=\"" + Px(px) + "\" y=\"" + Px(bottom + 18) + "\" text-anchor=\"middle\">" + t.label +
             "</text>";
  }
  for (const Tick& t : MakeTicks(y)) {
    if (!y.Valid(t.value)) continue;
    const double py = y.Map(t.value);
    if (py < y.to - 0.5 || py > y.from + 0.5) continue;
    svg += "<line x1=\"" + Px(kPlotLeft) + "\" y1=\"" + Px(py) + "\" x2=\"" + Px(kPlotLeft + kPlotWidth) +
           "\" y2=\"" + Px(py) + "\" stroke=\"" + (t.major ? "#ddd" : "#f0f0f0") + "\"/>";
    svg += "<line x1=\"" + Px(kPlotLeft - (t.major ? 5 : 3)) + "\" y1=\"" + Px(py) + "\" x2=\"" +
           Px(kPlotLeft) + "\" y2=\"" + Px(py) + "\" stroke=\"#666\"/>";
    if (!t.label.empty())
      svg += "<text x=\"" + Px(kPlotLeft - 8) + "\" y=\"" + Px(py + 4) + "\" text-anchor=\"end\">" + t.label +
             "</text>";
  }
  svg += "<text x=\"" + Px(kPlotLeft + kPlotWidth / 2) + "\" y=\"" + Px(bottom + 36) +
         "\" text-anchor=\"middle\">" + EscapeHtml(spec.x_label) + "</text>";
  svg += "<text transform=\"translate(14," + Px((top + bottom) / 2) +
         ") rotate(-90)\" text-anchor=\"middle\">" + EscapeHtml(spec.y_label) + "</text>";
  if (any_never) {
    svg += "<line x1=\"" + Px(kPlotLeft) + "\" y1=\"" + Px(never_y) + "\" x2=\"" +
           Px(kPlotLeft + kPlotWidth) + "\" y2=\"" + Px(never_y) +
           "\" stroke=\"#c33\" stroke-dasharray=\"2,3\"/>";
    svg += "<text x=\"" + Px(kPlotLeft - 8) + "\" y=\"" + Px(never_y + 4) +
           "\" text-anchor=\"end\" fill=\"#c33\">never</text>";
  }
  for (const auto& [value, label] : spec.y_guides) {
    if (!y.Valid(value)) continue;
    const double py = y.Map(value);
    if (py < y.to || py > y.from) continue;  // Guides never stretch the axes.
    svg += "<line x1=\"" + Px(kPlotLeft) + "\" y1=\"" + Px(py) + "\" x2=\"" + Px(kPlotLeft + kPlotWidth) +
           "\" y2=\"" + Px(py) + "\" stroke=\"#888\" stroke-dasharray=\"6,4\"/>";
    svg += "<text x=\"" + Px(kPlotLeft + kPlotWidth - 4) + "\" y=\"" + Px(py - 3) +
           "\" text-anchor=\"end\" fill=\"#666\" font-size=\"10\">" + EscapeHtml(label) + "</text>";
  }

  // Data: bands first so lines and markers stay on top.
  size_t skipped = 0;
  auto drawable = [&](const ChartPoint& p) { return x.Valid(p.x) && (p.never || y.Valid(p.y)); };
  size_t drawn_total = 0;
  for (const ChartSeries& s : spec.series) {
    if (s.band_lo.size() != s.band_hi.size() || s.band_lo.size() < 2) continue;
    std::string lower, upper;
    for (size_t i = 0; i < s.band_lo.size(); ++i) {
      const ChartPoint &a = s.band_lo[i], &b = s.band_hi[i];
      if (a.never || b.never || !drawable(a) || !drawable(b)) continue;
      lower += Px(x.Map(a.x)) + "," + Px(y.Map(a.y)) + " ";
      upper = Px(x.Map(b.x)) + "," + Px(y.Map(b.y)) + " " + upper;
    }
    if (!lower.empty())
      svg += "<polygon class=\"band\" points=\"" + lower + upper + "\" fill=\"" + s.color +
             "\" fill-opacity=\"0.22\" stroke=\"none\"/>";
  }
  for (const ChartSeries& s : spec.series) {
    std::string points;
    size_t drawn = 0;
    for (const ChartPoint& p : s.points) {
      if (!drawable(p)) {
        ++skipped;
        continue;
      }
      ++drawn_total;
      if (p.never) continue;
      points += Px(x.Map(p.x)) + "," + Px(y.Map(p.y)) + " ";
      ++drawn;
    }
    if (s.line && drawn >= 2) {
      svg += "<polyline points=\"" + points + "\" fill=\"none\" stroke=\"" + s.color +
             "\" stroke-width=\"1.8\"" + (s.dashed ? " stroke-dasharray=\"5,3\"" : "") + "><title>" +
             EscapeHtml(s.label) + "</title></polyline>";
    }
    if (s.marker == Marker::kNone) continue;
    for (const ChartPoint& p : s.points) {
      if (!drawable(p)) continue;
      // "Never" markers of one x share a row: spread them by shape so none hides another.
      const double px = x.Map(p.x) + (p.never ? 7.0 * (static_cast<int>(s.marker) - 3) : 0.0);
      svg += MarkerSvg(s.marker, px, p.never ? never_y : y.Map(p.y), s.color) +
             CloseMarker(s.marker, s.label + ": x " + FormatNumber(p.x) + ", y " +
                                       (p.never ? std::string("never") : FormatNumber(p.y)));
    }
  }

  // Legend.
  double ly = kTitleHeight + kRow;
  for (const LegendEntry& e : legend) {
    if (e.line) {
      svg += "<line x1=\"" + Px(kLegendLeft) + "\" y1=\"" + Px(ly - 4) + "\" x2=\"" + Px(kLegendLeft + 20) +
             "\" y2=\"" + Px(ly - 4) + "\" stroke=\"" + e.color + "\" stroke-width=\"2\"" +
             (e.dashed ? " stroke-dasharray=\"5,3\"" : "") + "/>";
    }
    if (e.marker != Marker::kNone)
      svg += MarkerSvg(e.marker, kLegendLeft + 10, ly - 4, e.color) + CloseMarker(e.marker, e.label);
    svg += "<text x=\"" + Px(kLegendLeft + 26) + "\" y=\"" + Px(ly) + "\">" +
           EscapeHtml(Truncate(e.label, 34)) + "</text>";
    ly += kRow;
  }
  if (drawn_total == 0) {
    svg += "<text x=\"" + Px(kPlotLeft + kPlotWidth / 2) + "\" y=\"" + Px((top + bottom) / 2) +
           "\" text-anchor=\"middle\" fill=\"#999\">no data yet</text>";
  }
  if (skipped > 0) {
    svg += "<text x=\"" + Px(kPlotLeft) + "\" y=\"" + Px(height - 4) + "\" fill=\"#a60\" font-size=\"10\">" +
           std::to_string(skipped) + " point(s) not drawn (not finite, or not positive on a log axis)</text>";
  }
  return svg + "</svg>";
}

}  // namespace haze::report
