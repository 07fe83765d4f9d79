// Internals of the experiment report (jobs/report.cpp): the grouped view of results.json and the charts
// drawn from it (rendered by jobs/svg_chart.h).
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "jobs/svg_chart.h"

namespace haze::report {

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
