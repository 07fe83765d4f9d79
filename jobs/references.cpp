#include "jobs/references.h"

#include <filesystem>
#include <fstream>

#include <spdlog/spdlog.h>

#include "engine/util/hash.h"
#include "engine/util/json_params.h"
#include "engine/util/version.h"
#include "integrators/registry.h"
#include "jobs/render_job.h"

namespace haze {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string ReferenceKey(const ReferenceRequest& r) {
  std::map<std::string, std::string> text;
  for (auto it = r.spec->params.begin(); it != r.spec->params.end(); ++it) text[it.key()] = ValueText(*it);
  // Resolved parameters: spelling a default explicitly gives the same key.
  const IntegratorParams params = ResolveParams(FindIntegrator(r.spec->integrator), text);
  const json identity = {{"scene_hash", r.scene_hash},        {"integrator", r.spec->integrator},
                         {"params", params.ToJson()},         {"passes", r.spec->budget.passes},
                         {"seconds", r.spec->budget.seconds}, {"seed", r.spec->seed},
                         {"order_layers", r.order_layers},    {"version", kVersion}};
  const std::string s = identity.dump();
  return Hex64(Xxh64(s));
}

namespace {

json ReadCompleteSidecar(const fs::path& path) {
  std::ifstream in(path);
  if (!in) return nullptr;
  try {
    json j = json::parse(in);
    if (j.is_object() && j.value("complete", false)) return j;
  } catch (const std::exception&) {
  }
  return nullptr;
}

}  // namespace

bool HasReference(const std::string& cache_dir, const std::string& key) {
  return !ReadCompleteSidecar(fs::path(cache_dir) / (key + ".json")).is_null() &&
         fs::exists(fs::path(cache_dir) / (key + ".exr"));
}

ReferenceImage GetOrRenderReference(const ReferenceRequest& r, const std::string& cache_dir, int threads,
                                    bool progress, const std::atomic<bool>* cancel) {
  ReferenceImage ref;
  ref.key = ReferenceKey(r);
  ref.exr_path = (fs::path(cache_dir) / (ref.key + ".exr")).string();
  ref.png_path = PreviewPath(ref.exr_path);
  ref.sidecar = ReadCompleteSidecar(SidecarPath(ref.exr_path));
  if (!ref.sidecar.is_null() && fs::exists(ref.exr_path)) {
    ref.from_cache = true;
    spdlog::info("reference {} for {}: from the cache", ref.key, r.scene_file);
    return ref;
  }
  RenderRequest req;
  req.scene_path = r.scene_file;
  req.scene_json = r.scene_json;
  req.scene_base_dir = r.scene_base_dir;
  req.integrator = r.spec->integrator;
  for (auto it = r.spec->params.begin(); it != r.spec->params.end(); ++it)
    req.params[it.key()] = ValueText(*it);
  req.budget = r.spec->budget;
  req.seed = r.spec->seed;
  req.threads = threads;
  req.order_layers = r.order_layers;
  req.output = ref.exr_path;
  req.progress = progress;
  req.cancel = cancel;
  req.sidecar_extra = {{"reference_key", ref.key}};
  spdlog::info("reference {} for {}: rendering with {} ({})", ref.key, r.scene_file, req.integrator,
               req.budget.passes > 0 ? std::to_string(req.budget.passes) + " passes"
                                     : std::to_string(req.budget.seconds) + " s");
  const RenderResult result = RunRender(req);
  if (result.stats.cancelled) {
    ref.key.clear();  // the sidecar says incomplete: the next run renders it again
    return ref;
  }
  ref.sidecar = result.sidecar;
  return ref;
}

}  // namespace haze
