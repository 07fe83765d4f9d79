// One render job: scene + integrator + budget -> EXR (all layers), JSON
// sidecar and PNG preview, all written atomically. Every input is checked
// before any work starts; a failed job writes nothing.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/graph/pipeline.h"

namespace haze {

struct RenderRequest {
  std::string scene_path;
  std::string integrator = "volpath";
  std::map<std::string, std::string> params;  // --set key=value
  RenderBudget budget;
  bool charge_tables = false;  // seconds budgets: the tables stage's time is taken from budget.seconds
  uint64_t seed = 1;
  int threads = 0;  // 0: all cores
  int64_t first_pass = 0;
  int order_layers = 3;  // order.0 .. order.{N-1}, order.Nplus
  std::string output;    // OUT.exr; OUT.json and OUT.png are written beside it
  // Shards: the final film's exact state goes to this .hzf file (its meta: the
  // sidecar) instead of the EXR, PNG and sidecar at `output`.
  std::string film_output;
  // Film accumulation block (film.h); 0: AccumulationBlock(budget). Shards
  // set the whole job's, so that their films merge into the unsplit one.
  int64_t accumulation_block = 0;
  double checkpoint_interval = 0;
  std::vector<double> checkpoint_seconds;  // schedules (see PipelineOptions)
  std::vector<int64_t> checkpoint_passes;
  double png_exposure = 0;
  bool progress = true;
  const std::atomic<bool>* cancel = nullptr;

  // Experiments: the scene as an already-edited document (overrides, sweeps)
  // instead of reading scene_path, which then only names it in messages.
  const nlohmann::json* scene_json = nullptr;
  std::string scene_base_dir;  // for relative mesh paths of scene_json
  // Called at every checkpoint and once on the final film, off the clock; its
  // results go to the sidecar as "checkpoints" (in order) and "final". With it
  // set, checkpoints measure only and write no images (a killed experiment job
  // restarts from scratch).
  std::function<nlohmann::json(const Film&, const PipelineStats&, bool final)> measure;
  nlohmann::json sidecar_extra = nlohmann::json::object();  // merged into the sidecar
};

struct RenderResult {
  PipelineStats stats;
  std::string exr_path, json_path, png_path;
  nlohmann::json sidecar;
};

RenderResult RunRender(const RenderRequest& request);

/// Writes OUT.exr (every layer), OUT.png and, last, the sidecar OUT.json:
/// its presence with "complete" says the EXR is whole.
void WriteRenderOutputs(const std::string& exr_path, const Film& film, const nlohmann::json& sidecar,
                        double png_exposure = 0);

/// Sidecar path and preview path for an output EXR path.
std::string SidecarPath(const std::string& exr_path);
std::string PreviewPath(const std::string& exr_path);

}  // namespace haze
