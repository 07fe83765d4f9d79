#include "jobs/report_charts.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

namespace haze::report {
namespace {

using nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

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

// ---- Results access.

const json* Find(const json& j, const std::string& key) {
  if (!j.is_object()) return nullptr;
  const auto it = j.find(key);
  return it == j.end() ? nullptr : &*it;
}
double Num(const json& j, const std::string& key) {
  const json* v = Find(j, key);
  return v && v->is_number() ? v->get<double>() : kNaN;
}
std::string Str(const json& j, const std::string& key) {
  const json* v = Find(j, key);
  if (!v || v->is_null()) return "";
  return v->is_string() ? v->get<std::string>() : v->dump();
}
const json& Obj(const json& j, const std::string& key) {
  static const json kEmpty = json::object();
  const json* v = Find(j, key);
  return v && v->is_object() ? *v : kEmpty;
}
const json& Arr(const json& j, const std::string& key) {
  static const json kEmpty = json::array();
  const json* v = Find(j, key);
  return v && v->is_array() ? *v : kEmpty;
}
std::string SweepLabel(const json& sweep) {
  std::string s;
  for (const auto& [key, value] : sweep.items())
    s += (s.empty() ? "" : " ") + key + "=" + (value.is_string() ? value.get<std::string>() : value.dump());
  return s;
}
double FinalMetric(const json& job, const std::string& layer, const std::string& key) {
  return Num(Obj(Obj(Obj(job, "final"), "metrics"), layer), key);
}
double Variant::GroupMetric(const std::string& layer, const std::string& metric) const {
  return group ? Num(Obj(Obj(*group, "metrics"), layer), metric) : kNaN;
}
int Variant::GroupSeeds(const std::string& layer) const {
  const double n = GroupMetric(layer, "seeds");  // Group metrics exist once all seeds (>= 2) are done.
  return std::isfinite(n) ? static_cast<int>(n) : 0;
}

// ---- Charts from results.

namespace {

bool Positive(double v) { return std::isfinite(v) && v > 0; }

// relMSE of one layer over render seconds: the checkpoints, then the final state when it is later.
std::vector<ChartPoint> ErrorCurve(const json& job, const std::string& layer) {
  std::vector<ChartPoint> curve;
  auto add = [&](const json& state) {
    const double t = Num(state, "seconds"), e = Num(Obj(Obj(state, "metrics"), layer), "rel_mse");
    if (Positive(t) && Positive(e) && (curve.empty() || t > curve.back().x)) curve.push_back({t, e});
  };
  for (const json& c : Arr(job, "checkpoints")) add(c);
  add(Obj(job, "final"));
  return curve;
}

// Log-log interpolation of a curve with ascending x; the caller keeps t inside its x range.
double Interpolate(const std::vector<ChartPoint>& c, double t) {
  const auto hi =
      std::lower_bound(c.begin(), c.end(), t, [](const ChartPoint& p, double v) { return p.x < v; });
  if (hi == c.begin()) return c.front().y;
  if (hi == c.end()) return c.back().y;
  const auto lo = hi - 1;
  const double f = std::log(t / lo->x) / std::log(hi->x / lo->x);
  return std::exp(std::log(lo->y) + f * std::log(hi->y / lo->y));
}

// Seconds to reach `threshold` for one job: +inf when never reached (null), NaN when not recorded.
double TimeToError(const json& job, double threshold) {
  for (const auto& [key, value] : Obj(job, "time_to_error").items()) {
    char* end = nullptr;
    const double k = std::strtod(key.c_str(), &end);
    if (end == key.c_str() || std::abs(k - threshold) > 1e-6 * std::abs(threshold)) continue;
    return value.is_number() ? value.get<double>() : INFINITY;  // Keys are printed numbers; match by value.
  }
  return kNaN;
}

bool Done(const json& job) { return Str(job, "status") == "done"; }

ChartSpec NewChart(Results& r, const std::string& kind, const std::string& title, const std::string& x_label,
                   const std::string& y_label) {
  ChartSpec spec;
  spec.id = r.NextId();
  spec.kind = kind;
  spec.title = title;
  spec.x_label = x_label;
  spec.y_label = y_label;
  return spec;
}

ChartSeries NewSeries(const std::string& label, const std::string& color, std::vector<ChartPoint> points,
                      bool line, Marker marker, bool dashed = false) {
  ChartSeries s;
  s.label = label;
  s.color = color;
  s.points = std::move(points);
  s.line = line;
  s.marker = marker;
  s.dashed = dashed;
  return s;
}

}  // namespace

std::string ErrorVsTimeChart(Results& r, const Block& b, const std::string& layer) {
  ChartSpec spec = NewChart(r, "error-vs-time", "relMSE vs time: " + b.label + ", layer " + layer,
                            "render time [s]", "relMSE");
  spec.data = {{"scene", b.scene}, {"layer", layer}};
  for (double t : r.thresholds) spec.y_guides.push_back({t, FormatNumber(t)});
  for (const Variant& v : b.variants) {
    std::vector<std::vector<ChartPoint>> curves;
    for (const json* job : v.jobs) {
      auto c = ErrorCurve(*job, layer);
      if (!c.empty()) curves.push_back(std::move(c));
    }
    const std::string color = SeriesColor(v.color);
    if (curves.empty()) continue;
    if (curves.size() == 1) {
      const Marker marker = curves[0].size() < 2 ? Marker::kCircle : Marker::kNone;
      spec.series.push_back(NewSeries(v.label, color, curves[0], true, marker));
      continue;
    }
    // Several seeds: resample every curve on the union of their times where all of them are defined.
    double from = 0, to = INFINITY;
    std::vector<double> grid;
    for (const auto& c : curves) {
      from = std::max(from, c.front().x);
      to = std::min(to, c.back().x);
      for (const ChartPoint& p : c) grid.push_back(p.x);
    }
    std::sort(grid.begin(), grid.end());
    grid.erase(std::unique(grid.begin(), grid.end()), grid.end());
    ChartSeries mean =
        NewSeries(v.label + " (" + std::to_string(curves.size()) + " seeds)", color, {}, true, Marker::kNone);
    for (double t : grid) {
      if (t < from || t > to) continue;
      double lo = INFINITY, hi = 0, sum = 0;
      for (const auto& c : curves) {
        const double e = Interpolate(c, t);
        lo = std::min(lo, e), hi = std::max(hi, e), sum += e;
      }
      mean.points.push_back({t, sum / static_cast<double>(curves.size())});
      mean.band_lo.push_back({t, lo});
      mean.band_hi.push_back({t, hi});
    }
    if (mean.points.size() < 2) {  // The seeds' time ranges do not overlap: draw each seed.
      for (size_t i = 0; i < curves.size(); ++i) {
        spec.series.push_back(NewSeries(v.label, color, curves[i], true, Marker::kCircle));
        spec.series.back().in_legend = i == 0;
      }
      continue;
    }
    spec.series.push_back(std::move(mean));
  }
  return RenderChart(spec);
}

std::string SpeedVsAccuracyChart(Results& r, const Block& b) {
  const std::string& layer = r.Primary();
  ChartSpec spec =
      NewChart(r, "speed-vs-accuracy", "Speed vs accuracy: " + b.label,
               "bias floor (" + layer + " bias\u00b2 over seeds; with one seed the final relMSE)",
               "time to reach relMSE threshold [s]");
  spec.data = {{"scene", b.scene}, {"layer", layer}};
  const double budget = Num(Obj(r.root, "budget"), "seconds");
  if (Positive(budget)) spec.y_include.push_back(budget);  // The axis reaches the budget, the latest time.
  for (const Variant& v : b.variants) {
    std::vector<const json*> done;
    for (const json* job : v.jobs)
      if (Done(*job)) done.push_back(job);
    if (done.empty()) continue;
    const double bias2 = v.GroupMetric(layer, "bias2");
    const double floor =
        v.GroupSeeds(layer) >= 2 && std::isfinite(bias2) ? bias2 : FinalMetric(*done[0], layer, "rel_mse");
    spec.legend.push_back({v.label, SeriesColor(v.color), Marker::kCircle});
    for (size_t k = 0; k < r.thresholds.size(); ++k) {
      std::vector<double> times;  // Median over seeds, never-reached counting as infinitely slow.
      for (const json* job : done) {
        const double t = TimeToError(*job, r.thresholds[k]);
        if (!std::isnan(t)) times.push_back(t);
      }
      if (times.empty()) continue;
      std::sort(times.begin(), times.end());
      const size_t n = times.size();
      const double median = n % 2 ? times[n / 2] : 0.5 * (times[n / 2 - 1] + times[n / 2]);
      const ChartPoint p{floor, median, !std::isfinite(median)};
      spec.series.push_back(NewSeries(v.label + ", relMSE " + FormatNumber(r.thresholds[k]),
                                      SeriesColor(v.color), {p}, false, MarkerForIndex(k)));
      spec.series.back().in_legend = false;
    }
  }
  for (size_t k = 0; k < r.thresholds.size(); ++k)
    spec.legend.push_back({"relMSE \u2264 " + FormatNumber(r.thresholds[k]), "#555", MarkerForIndex(k)});
  return RenderChart(spec);
}

std::vector<std::string> MethodAxisCharts(Results& r, const Block& b) {
  // Axes whose every value is a number, in order of first appearance.
  std::vector<std::string> axes;
  std::map<std::string, std::vector<double>> values;
  std::map<std::string, bool> numeric;
  for (const Variant& v : b.variants) {
    for (const auto& [name, value] : v.method_sweep.items()) {
      if (!numeric.count(name)) axes.push_back(name), numeric[name] = true;
      numeric[name] = numeric[name] && value.is_number();
      if (value.is_number()) values[name].push_back(value.get<double>());
    }
  }
  const std::string& layer = r.Primary();
  std::vector<std::string> charts;
  for (const std::string& axis : axes) {
    std::vector<double>& xs = values[axis];
    std::sort(xs.begin(), xs.end());
    if (!numeric[axis] || std::unique(xs.begin(), xs.end()) - xs.begin() < 2) continue;
    ChartSpec spec = NewChart(r, "method-axis", "Final error vs " + axis + ": " + b.label, axis,
                              "final relMSE, bias\u00b2 (" + layer + ")");
    spec.data = {{"scene", b.scene}, {"axis", axis}, {"layer", layer}};
    spec.log_x = false;
    // One line per method and setting of the other method-sweep axes.
    std::map<std::string, size_t> lines;  // key -> index of its relMSE series; bias² follows it
    for (const Variant& v : b.variants) {
      const json* x = Find(v.method_sweep, axis);
      if (!x) continue;
      json rest = v.method_sweep;
      rest.erase(axis);
      const std::string key = v.method + "\n" + rest.dump();
      if (!lines.count(key)) {
        const std::string label = v.method + (rest.empty() ? "" : " " + SweepLabel(rest));
        lines[key] = spec.series.size();
        spec.series.push_back(NewSeries(label + " relMSE", SeriesColor(v.color), {}, true, Marker::kCircle));
        spec.series.push_back(
            NewSeries(label + " bias\u00b2", SeriesColor(v.color), {}, true, Marker::kSquare, true));
      }
      double rel = v.GroupMetric(layer, "rel_mse");
      if (!std::isfinite(rel)) {  // No group yet: the mean over finished seeds.
        double sum = 0;
        int n = 0;
        for (const json* job : v.jobs) {
          const double e = FinalMetric(*job, layer, "rel_mse");
          if (Done(*job) && std::isfinite(e)) sum += e, ++n;
        }
        rel = n ? sum / n : kNaN;
      }
      const double x_value = x->get<double>();
      if (std::isfinite(rel)) spec.series[lines[key]].points.push_back({x_value, rel});
      const double bias2 = v.GroupMetric(layer, "bias2");
      if (v.GroupSeeds(layer) >= 2 && std::isfinite(bias2))
        spec.series[lines[key] + 1].points.push_back({x_value, bias2});
    }
    for (ChartSeries& s : spec.series) {
      std::sort(s.points.begin(), s.points.end(),
                [](const ChartPoint& p, const ChartPoint& q) { return p.x < q.x; });
      s.in_legend = !s.points.empty();
    }
    charts.push_back(RenderChart(spec));
  }
  return charts;
}

}  // namespace haze::report
