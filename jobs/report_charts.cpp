#include "jobs/report_charts.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace haze::report {

using nlohmann::json;

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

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
        std::string label = v.method;
        if (!rest.empty()) label.append(" ").append(SweepLabel(rest));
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
