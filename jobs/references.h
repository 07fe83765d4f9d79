// Reference images of experiments: rendered by the manifest's reference
// method when missing and kept in a cache keyed by a hash of what determines
// them (scene content, resolution, reference method and parameters, budget,
// seed, order layers, haze version), so runs and manifests share them.
#pragma once

#include <atomic>
#include <string>

#include <nlohmann/json.hpp>

#include "jobs/manifest.h"

namespace haze {

struct ReferenceRequest {
  const nlohmann::json* scene_json = nullptr;
  std::string scene_file, scene_base_dir;  // messages, relative meshes
  uint64_t scene_hash = 0;                 // Scene::hash of the parsed document
  const ReferenceSpec* spec = nullptr;
  int order_layers = 3;
};

/// The cache key: 16 hex digits.
std::string ReferenceKey(const ReferenceRequest& request);

struct ReferenceImage {
  std::string key;
  std::string exr_path, png_path;  // in the cache
  nlohmann::json sidecar;
  bool from_cache = false;
};

/// True when the cache holds the finished reference (its sidecar says complete).
bool HasReference(const std::string& cache_dir, const std::string& key);

/// Loads the cached reference or renders it into the cache (atomically; an
/// interrupted render leaves nothing that counts as finished). The key comes
/// back empty when `cancel` interrupted the render.
ReferenceImage GetOrRenderReference(const ReferenceRequest& request, const std::string& cache_dir,
                                    int threads, bool progress, const std::atomic<bool>* cancel);

}  // namespace haze
