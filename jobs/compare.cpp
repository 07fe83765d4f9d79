#include "jobs/compare.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include <nlohmann/json.hpp>

namespace haze {

using json = nlohmann::json;

namespace {

json ReadResults(const std::string& dir) {
  const std::string path = (std::filesystem::path(dir) / "results.json").string();
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open (not a results directory of `haze run`?)");
  try {
    json j = json::parse(in);
    if (!j.contains("jobs") || !j["jobs"].is_array()) throw std::runtime_error("no \"jobs\" array");
    return j;
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

const json* FinalMetric(const json& job, const std::string& layer, const std::string& metric) {
  if (!job.contains("final")) return nullptr;
  const json& m = job["final"]["metrics"];
  if (!m.contains(layer) || !m[layer].contains(metric)) return nullptr;
  return &m[layer][metric];
}

}  // namespace

CompareOutcome CompareResults(const CompareOptions& o) {
  const json a = ReadResults(o.old_dir), b = ReadResults(o.new_dir);
  std::map<std::string, const json*> old_jobs;
  for (const json& j : a["jobs"]) old_jobs[j.value("id", "")] = &j;

  CompareOutcome out;
  char line[512];
  for (const json& nj : b["jobs"]) {
    const std::string id = nj.value("id", "");
    const auto it = old_jobs.find(id);
    if (it == old_jobs.end() || it->second->value("status", "") != "done") {
      ++out.missing;  // nothing to compare against
      continue;
    }
    const json& oj = *it->second;
    if (nj.value("status", "") != "done") {
      ++out.regressed;
      std::snprintf(line, sizeof line, "REGRESSED %-48s finished before, now %s\n", id.c_str(),
                    nj.value("status", "?").c_str());
      out.table += line;
      continue;
    }
    for (const std::string& metric : o.metrics) {
      const json* x = FinalMetric(oj, o.layer, metric);
      const json* y = FinalMetric(nj, o.layer, metric);
      if (!x || !y) {
        ++out.missing;
        continue;
      }
      ++out.compared;
      // A metric that became non-finite (null) is a regression; errors compare by magnitude.
      const bool was_finite = x->is_number(), is_finite = y->is_number();
      const double vx = was_finite ? std::abs(x->get<double>()) : 0,
                   vy = is_finite ? std::abs(y->get<double>()) : 0;
      const bool worse =
          (was_finite && !is_finite) || (is_finite && was_finite && vy > vx * (1 + o.tolerance) + 1e-300);
      const bool better = is_finite && was_finite && vy * (1 + o.tolerance) < vx;
      out.regressed += worse;
      out.improved += better;
      std::snprintf(line, sizeof line, "%-9s %-48s %s.%s %.4g -> %.4g\n",
                    worse ? "REGRESSED" : (better ? "improved" : "ok"), id.c_str(), o.layer.c_str(),
                    metric.c_str(), vx, vy);
      out.table += line;
    }
  }
  return out;
}

}  // namespace haze
