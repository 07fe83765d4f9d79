#include "jobs/experiment_state.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <thread>

#include <spdlog/spdlog.h>

#include "engine/scene/scene.h"
#include "engine/util/atomic_file.h"
#include "engine/util/hash.h"
#include "engine/util/json_params.h"
#include "engine/util/version.h"
#include "integrators/registry.h"
#include "jobs/metrics.h"
#include "jobs/references.h"
#include "jobs/report.h"

namespace haze {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// The first line of `path` that starts with `prefix`, after it; "" if none.
std::string FieldOf(const char* path, const std::string& prefix) {
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(prefix, 0) == 0) return line.substr(prefix.size());
  return "";
}

// JSON number, or null for NaN/Inf (JSON has no such numbers).
json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json MetricsJson(const LayerMetrics& m) {
  return {{"mse", Num(m.mse)},
          {"rel_mse", Num(m.rel_mse)},
          {"smape", Num(m.smape)},
          {"mape", Num(m.mape)},
          {"bias", Num(m.bias)},
          {"rel_bias", Num(m.rel_bias)},
          {"nan_fraction", Num(m.nan_fraction)},
          {"fireflies", m.fireflies},
          {"pixels", m.pixels}};
}

// Pixels whose camera ray (through the pixel centre) first meets a shape that
// holds a medium, or every pixel when the camera sits in one.
std::vector<uint8_t> MediumMask(const Scene& scene) {
  const Camera& cam = scene.camera;
  std::vector<uint8_t> mask(size_t(cam.width) * size_t(cam.height), scene.camera_medium >= 0 ? 1 : 0);
  if (scene.camera_medium >= 0) return mask;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      SurfaceHit hit;
      if (scene.Intersect(cam.GenerateRay(x + 0.5, y + 0.5), &hit) && hit.shape >= 0 &&
          scene.shapes[size_t(hit.shape)].interior_medium >= 0)
        mask[size_t(y) * size_t(cam.width) + size_t(x)] = 1;
    }
  return mask;
}

// The reference's own noise in relMSE units: mean over the (masked, finite)
// colour values of Var[ref mean] / (ref^2 + eps). Its expected share in every
// measured relMSE and bias^2, so bias^2 is reported with it subtracted.
double ReferenceRelVariance(const ImageFile& ref, const std::vector<uint8_t>& mask, double eps) {
  const ImageLayer& b = FindLayer(ref, "color", "reference");
  const ImageLayer& v = FindLayer(ref, "variance", "reference");
  double sum = 0;
  int64_t n = 0;
  for (size_t p = 0; p < size_t(b.width) * size_t(b.height); ++p) {
    if (!mask.empty() && !mask[p]) continue;
    for (size_t c = 0; c < 3; ++c) {
      const double y = b.rgb[3 * p + c], var = v.rgb[3 * p + c];
      if (!std::isfinite(y) || !std::isfinite(var)) continue;
      sum += var / (y * y + eps);
      ++n;
    }
  }
  return n > 0 ? sum / double(n) : 0;
}

std::string PointId(const ExperimentJob& job) { return job.scene->id + json(job.scene_sweep).dump(); }

std::string PointLabel(const ExperimentJob& job) {
  std::string label = job.scene->id;
  for (const auto& [k, v] : job.scene_sweep) label += " " + k + "=" + ValueText(v);
  return label;
}

std::vector<std::string> MetricLayers(const Manifest& m, const ImageFile& reference) {
  if (!m.metrics.layers.empty()) return m.metrics.layers;
  std::vector<std::string> layers;
  for (const ImageLayer& l : reference.layers)
    if (l.name != "variance") layers.push_back(l.name);
  return layers;
}

// Sum of the order layers for orders >= from (order.k ... order.<N>plus),
// plus "ms" when `with_ms`: what a table method puts into orders >= m.
ImageLayer OrdersFrom(const std::vector<ImageLayer>& image, int from, int buckets, bool with_ms) {
  ImageLayer sum;
  auto add = [&](const std::string& name) {
    for (const ImageLayer& l : image)
      if (l.name == name) {
        if (sum.rgb.empty())
          sum = l;
        else
          for (size_t i = 0; i < sum.rgb.size(); ++i) sum.rgb[i] += l.rgb[i];
      }
  };
  for (int k = from; k < buckets; ++k) add("order." + std::to_string(k));
  add("order." + std::to_string(buckets) + "plus");
  if (with_ms) add("ms");
  return sum;
}

json Measure(const std::vector<ImageLayer>& image, const ScenePoint& point, const Manifest& m,
             const std::vector<std::string>& layers, int ms_order) {
  MetricOptions options;
  options.epsilon = m.metrics.epsilon;
  options.firefly_k = m.metrics.firefly_k;
  const std::vector<uint8_t> none;
  json out = json::object();
  for (const std::string& name : layers) {
    const ImageLayer* a = nullptr;
    for (const ImageLayer& l : image)
      if (l.name == name) a = &l;
    if (!a) continue;
    const ImageLayer& b = FindLayer(point.reference, name, "reference " + point.ref_key);
    out[name] = MetricsJson(ComputeMetrics(*a, b, m.metrics.mask == "medium" ? point.mask : none, options));
  }
  // A table method's "ms" layer mixes every order >= m, so no order layer of
  // the reference matches it: compare orders >= m of both (ms included) under
  // "orders>=m", the part whose bias the tables decide.
  const bool has_ms =
      std::any_of(image.begin(), image.end(), [](const ImageLayer& l) { return l.name == "ms"; });
  if (has_ms && ms_order > 0 && ms_order <= m.order_layers) {
    const ImageLayer a = OrdersFrom(image, ms_order, m.order_layers, true);
    const ImageLayer b = OrdersFrom(point.reference.layers, ms_order, m.order_layers, false);
    if (!a.rgb.empty() && !b.rgb.empty())
      out["orders>=" + std::to_string(ms_order)] =
          MetricsJson(ComputeMetrics(a, b, m.metrics.mask == "medium" ? point.mask : none, options));
  }
  return out;
}

json TimeToErrorJson(const json& sidecar, const std::vector<double>& thresholds) {
  std::vector<std::pair<double, double>> curve;
  auto add = [&](const json& c) {
    const json* e =
        c.contains("metrics") && c["metrics"].contains("color") ? &c["metrics"]["color"]["rel_mse"] : nullptr;
    if (e && e->is_number()) curve.emplace_back(c.at("seconds").get<double>(), e->get<double>());
  };
  for (const json& c : sidecar.value("checkpoints", json::array())) add(c);
  if (sidecar.contains("final")) add(sidecar["final"]);
  json out = json::object();
  for (double t : thresholds) {
    const auto reached = TimeToError(curve, t);
    out[ValueText(json(t))] = reached ? json(*reached) : json(nullptr);
  }
  return out;
}

std::string JobHash(const ExperimentJob& job, const Manifest& m, const ScenePoint& point) {
  const json identity = {
      {"scene_hash", point.scene_hash},
      {"integrator", job.method->integrator},
      {"params", job.params},
      {"seed", job.seed},
      {"passes", m.budget.passes},
      {"seconds", m.budget.seconds},
      {"charge_tables", m.charge_tables},
      {"cp_seconds", m.checkpoints.seconds},
      {"cp_passes", m.checkpoints.passes},
      {"reference", point.ref_key},
      {"order_layers", m.order_layers},
      {"metrics", {m.metrics.layers, m.metrics.mask, m.metrics.epsilon, m.metrics.firefly_k}},
      {"version", kVersion}};
  const std::string s = identity.dump();
  return Hex64(Xxh64(s));
}

json JobEntry(const ExperimentJob& job, const std::string& status, const json& sidecar,
              const std::string& ref_key, const Manifest& m) {
  json sweep = json::object();
  for (const auto& [k, v] : job.scene_sweep) sweep[k] = v;
  for (const auto& [k, v] : job.method_sweep) sweep[k] = v;
  const std::string dir = "jobs/" + job.id;
  json e = {{"id", job.id},
            {"scene", job.scene->id},
            {"method", job.method->id},
            {"integrator", job.method->integrator},
            {"seed", job.seed},
            {"sweep", sweep},
            {"scene_sweep", json(job.scene_sweep)},
            {"method_sweep", json(job.method_sweep)},
            {"params", job.params_json},
            {"status", status},
            {"dir", dir},
            {"image", dir + "/image.exr"},
            {"preview", dir + "/image.png"},
            {"reference", ref_key}};
  if (sidecar.is_object()) {
    if (sidecar.contains("params")) e["params"] = sidecar["params"];
    if (sidecar.contains("error")) e["error"] = sidecar["error"];
    for (const char* k : {"passes", "cpu_seconds", "table_seconds", "tables", "render_budget_seconds",
                          "discarded_samples", "checkpoints", "final"})
      if (sidecar.contains(k)) e[k] = sidecar[k];
    if (sidecar.contains("wall_seconds")) e["render_seconds"] = sidecar["wall_seconds"];
    if (status == "done") e["time_to_error"] = TimeToErrorJson(sidecar, m.metrics.thresholds);
  }
  return e;
}

// Bias^2 / variance of every group of jobs that differ only by seed and are all done.
json GroupEntries(const std::vector<ExperimentJob>& jobs, const std::vector<json>& entries,
                  const std::map<std::string, ScenePoint>& points, const fs::path& dir, const Manifest& m,
                  std::map<std::string, json>& cache) {
  std::map<std::string, std::vector<size_t>> groups;
  std::vector<std::string> order;
  for (size_t i = 0; i < jobs.size(); ++i) {
    const std::string key = jobs[i].scene->id + "|" + jobs[i].method->id + "|" + entries[i]["sweep"].dump();
    if (!groups.count(key)) order.push_back(key);
    groups[key].push_back(i);
  }
  json out = json::array();
  for (const std::string& key : order) {
    const std::vector<size_t>& members = groups[key];
    const ExperimentJob& first = jobs[members[0]];
    json g = {
        {"scene", first.scene->id}, {"method", first.method->id}, {"sweep", entries[members[0]]["sweep"]}};
    json seeds = json::array(), ids = json::array();
    bool all_done = true;
    for (size_t i : members) {
      seeds.push_back(jobs[i].seed);
      ids.push_back(jobs[i].id);
      all_done &= entries[i]["status"] == "done";
    }
    g["seeds"] = seeds;
    g["jobs"] = ids;
    if (all_done && members.size() >= 2) {
      if (!cache.count(key)) {
        const ScenePoint& point = points.at(PointId(first));
        std::vector<ImageFile> images;
        for (size_t i : members) images.push_back(ReadExr(dir / entries[i]["image"].get<std::string>()));
        MetricOptions options;
        options.epsilon = m.metrics.epsilon;
        const std::vector<uint8_t> none;
        json metrics = json::object();
        for (const std::string& layer : MetricLayers(m, point.reference)) {
          std::vector<const ImageLayer*> layers;
          for (const ImageFile& f : images) layers.push_back(&FindLayer(f, layer, "job image"));
          const SeedStatistics s =
              ComputeSeedStatistics(layers, FindLayer(point.reference, layer, "reference"),
                                    m.metrics.mask == "medium" ? point.mask : none, options);
          metrics[layer] = {{"rel_mse", Num(s.rel_mse)},
                            {"bias2", Num(s.bias2)},
                            {"variance", Num(s.variance)},
                            {"seeds", s.seeds}};
          if (layer == "color") {  // the reference's noise is not the method's bias
            metrics[layer]["bias2_raw"] = Num(s.bias2);
            metrics[layer]["bias2"] = Num(s.bias2 - point.ref_rel_variance);
            metrics[layer]["reference_variance"] = Num(point.ref_rel_variance);
          }
        }
        cache[key] = metrics;
      }
      g["metrics"] = cache[key];
    }
    out.push_back(g);
  }
  return out;
}

// Not fs::copy_file: libstdc++ reports a copy that a full disk cuts short as "Input/output error", naming
// only the temporary file; WriteBytesAtomically names `to` and says "No space left on device".
void CopyAtomically(const fs::path& from, const fs::path& to) {
  std::ifstream in(from, std::ios::binary);
  const std::string bytes(std::istreambuf_iterator<char>(in), {});
  if (!in.is_open() || in.bad()) throw std::runtime_error("cannot read '" + from.string() + "'");
  WriteBytesAtomically(to, {bytes});
}

std::string BudgetText(const RenderBudget& b) {
  return b.passes > 0 ? std::to_string(b.passes) + " passes" : json(b.seconds).dump() + " s";
}

}  // namespace

std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

json MachineJson() {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  std::string cpu = FieldOf("/proc/cpuinfo", "model name\t: ");
  std::string os = FieldOf("/etc/os-release", "PRETTY_NAME=");
  if (os.size() >= 2 && os.front() == '"') os = os.substr(1, os.size() - 2);
  return {{"hostname", host}, {"cores", std::thread::hardware_concurrency()}, {"cpu", cpu}, {"os", os}};
}

json ReadJsonOrNull(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return nullptr;
  try {
    return json::parse(in);
  } catch (const std::exception&) {
    return nullptr;
  }
}

ExperimentState::ExperimentState(const Manifest& manifest, std::vector<ExperimentJob> jobs, fs::path dir)
    : m_(manifest),
      jobs_(std::move(jobs)),
      dir_(std::move(dir)),
      results_(json::object()),
      last_report_(std::chrono::steady_clock::now() - std::chrono::hours(1)) {
  // The scene points, their hashes and masks (each scene document is parsed once more here).
  for (const ExperimentJob& job : jobs_) {
    const std::string id = PointId(job);
    if (points_.count(id)) continue;
    ScenePoint p;
    p.job = &job;
    const auto scene = ParseScene(job.scene_json, job.scene->file, job.scene_base_dir);
    p.scene_hash = scene->hash;
    if (m_.metrics.mask == "medium") p.mask = MediumMask(*scene);
    ReferenceRequest rr{&job.scene_json, job.scene->file, job.scene_base_dir,
                        p.scene_hash,    &m_.reference,   m_.order_layers};
    p.ref_key = ReferenceKey(rr);
    points_[id] = std::move(p);
    point_order_.push_back(id);
  }
  for (const ExperimentJob& job : jobs_) {
    hashes_.push_back(haze::JobHash(job, m_, points_.at(PointId(job))));
    entries_.push_back(JobEntry(job, "pending", nullptr, points_.at(PointId(job)).ref_key, m_));
  }
}

const ScenePoint& ExperimentState::PointOf(size_t job) const { return points_.at(PointId(jobs_[job])); }

int ExperimentState::MsOrder(size_t job) const {
  const IntegratorEntry& entry = FindIntegrator(jobs_[job].method->integrator);
  return entry.uses_ms_tables ? ResolveParams(entry, jobs_[job].params).Int("ms_order") : 0;
}

void ExperimentState::PrintPlan(const std::string& ref_dir) const {
  double seconds = 0;
  int64_t passes = 0;
  std::printf("%zu jobs -> %s\n", jobs_.size(), dir_.string().c_str());
  for (const ExperimentJob& job : jobs_)
    std::printf("  %-48s %-10s %s\n", job.id.c_str(), job.method->integrator.c_str(),
                BudgetText(m_.budget).c_str());
  seconds += m_.budget.seconds * double(jobs_.size());
  passes += m_.budget.passes * int64_t(jobs_.size());
  int missing = 0;
  for (const std::string& id : point_order_) {
    const ScenePoint& p = points_.at(id);
    const bool cached = HasReference(ref_dir, p.ref_key);
    missing += cached ? 0 : 1;
    std::printf("  reference %s for %s: %s\n", p.ref_key.c_str(), PointLabel(*p.job).c_str(),
                cached ? "cached" : ("to render, " + BudgetText(m_.reference.budget)).c_str());
  }
  seconds += m_.reference.budget.seconds * missing;
  passes += m_.reference.budget.passes * missing;
  std::printf("total budget: %s%s%s\n", seconds > 0 ? (json(seconds).dump() + " s").c_str() : "",
              seconds > 0 && passes > 0 ? " + " : "",
              passes > 0 ? (std::to_string(passes) + " passes").c_str() : "");
}

bool ExperimentState::LoadReferences(const std::string& ref_dir, int threads, bool progress,
                                     const std::atomic<bool>* cancel) {
  // Every job of a point is measured against the same image.
  results_["references"] = json::array();
  for (const std::string& id : point_order_) {
    ScenePoint& p = points_[id];
    const ExperimentJob& job = *p.job;
    ReferenceRequest rr{&job.scene_json, job.scene->file, job.scene_base_dir,
                        p.scene_hash,    &m_.reference,   m_.order_layers};
    const ReferenceImage ref = GetOrRenderReference(rr, ref_dir, threads, progress, cancel);
    if (ref.key.empty()) return false;
    const std::string local = "references/" + ref.key;
    CopyAtomically(ref.exr_path, dir_ / (local + ".exr"));
    if (fs::exists(ref.png_path)) CopyAtomically(ref.png_path, dir_ / (local + ".png"));
    p.reference = ReadExr(dir_ / (local + ".exr"));
    p.ref_rel_variance = ReferenceRelVariance(
        p.reference, m_.metrics.mask == "medium" ? p.mask : std::vector<uint8_t>{}, m_.metrics.epsilon);
    p.entry = {{"key", ref.key},
               {"scene", job.scene->id},
               {"sweep", json(job.scene_sweep)},
               {"image", local + ".exr"},
               {"preview", local + ".png"},
               {"integrator", m_.reference.integrator},
               {"params", ref.sidecar.value("params", json::object())},
               {"passes", ref.sidecar.value("passes", 0)},
               {"render_seconds", ref.sidecar.value("wall_seconds", 0.0)},
               {"rel_variance", Num(p.ref_rel_variance)},
               {"from_cache", ref.from_cache}};
    results_["references"].push_back(p.entry);
  }
  results_["metric_layers"] = MetricLayers(m_, points_.at(point_order_[0]).reference);
  return true;
}

json ExperimentState::Measure(size_t job, const Film& film, double seconds, double cpu_seconds) const {
  const ScenePoint& point = PointOf(job);
  const std::vector<ImageLayer> image = film.ToImageLayers();
  return json{{"seconds", seconds},
              {"cpu_seconds", cpu_seconds},
              {"passes", film.passes()},
              {"metrics", haze::Measure(image, point, m_, MetricLayers(m_, point.reference), MsOrder(job))}};
}

void ExperimentState::BeginResults(bool resume) {
  const json references = results_.value("references", json::array());
  const json metric_layers = results_.value("metric_layers", json(nullptr));
  results_ = {
      {"format", "haze-results-1"},
      {"name", m_.name},
      {"description", m_.description},
      {"haze_version", kVersion},
      {"manifest_file", fs::absolute(m_.file).string()},
      {"manifest", m_.json},
      {"started_at", UtcNow()},
      {"machine", MachineJson()},
      {"budget",
       {{"seconds", m_.budget.seconds}, {"passes", m_.budget.passes}, {"charge_tables", m_.charge_tables}}},
      {"thresholds", m_.metrics.thresholds},
      {"mask", m_.metrics.mask},
      {"epsilon", m_.metrics.epsilon},
      {"tables", json::array()},
      {"references", references}};
  if (!metric_layers.is_null()) results_["metric_layers"] = metric_layers;
  const fs::path results_path = dir_ / "results.json";
  if (resume && fs::exists(results_path)) {
    const json old = ReadJsonOrNull(results_path);
    if (old.is_object() && old.contains("started_at")) results_["started_at"] = old["started_at"];
  }
}

json ExperimentState::Entry(size_t job, const std::string& status, const json& sidecar) const {
  return JobEntry(jobs_[job], status, sidecar, PointOf(job).ref_key, m_);
}

void ExperimentState::SetJob(size_t job, const std::string& status, const json& sidecar) {
  entries_[job] = Entry(job, status, sidecar);
}

json ExperimentState::GroupEntries() {
  return haze::GroupEntries(jobs_, entries_, points_, dir_, m_, group_cache_);
}

void ExperimentState::WriteResults(bool final_write) {
  results_["updated_at"] = UtcNow();
  results_["jobs"] = entries_;
  // One row per table of each job's tables stage (built, or loaded from the
  // cache a previous job filled), timed apart from its render.
  results_["tables"] = json::array();
  for (const json& e : entries_) {
    if (!e.contains("tables") || !e["tables"].contains("list")) continue;
    for (json row : e["tables"]["list"]) {
      row["job"] = e["id"];
      results_["tables"].push_back(row);
    }
  }
  results_["groups"] = GroupEntries();
  WriteTextAtomically(dir_ / "results.json", results_.dump(2) + "\n");
  // The report (heavier: it embeds images) at most every few seconds while
  // jobs run, and always at the end.
  const auto now = std::chrono::steady_clock::now();
  if (!final_write && now - last_report_ < std::chrono::seconds(10)) return;
  last_report_ = now;
  try {
    WriteReport(dir_);
  } catch (const std::exception& e) {
    spdlog::warn("report not written: {}", e.what());
  }
}

}  // namespace haze
