// One render job: scene + integrator + budget -> EXR (all layers), JSON
// sidecar and PNG preview, all written atomically. Every input is checked
// before any work starts; a failed job writes nothing.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/graph/pipeline.h"

namespace haze {

struct RenderRequest {
  std::string scene_path;
  std::string integrator = "volpath";
  std::map<std::string, std::string> params;  // --set key=value
  RenderBudget budget;
  uint64_t seed = 1;
  int threads = 0;  // 0: all cores
  int64_t first_pass = 0;
  int order_layers = 3;  // order.0 .. order.{N-1}, order.Nplus
  std::string output;    // OUT.exr; OUT.json and OUT.png are written beside it
  double checkpoint_interval = 0;
  double png_exposure = 0;
  bool progress = true;
  const std::atomic<bool>* cancel = nullptr;
};

struct RenderResult {
  PipelineStats stats;
  std::string exr_path, json_path, png_path;
  nlohmann::json sidecar;
};

RenderResult RunRender(const RenderRequest& request);

/// Sidecar path and preview path for an output EXR path.
std::string SidecarPath(const std::string& exr_path);
std::string PreviewPath(const std::string& exr_path);

}  // namespace haze
