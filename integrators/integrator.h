// The interface every job type implements. The pipeline (engine/graph)
// calls it per pass: an optional light pass, then RenderTile over disjoint
// tiles in parallel, then an optional serial FinishPass (e.g. merging the
// splats of light paths in a fixed order). Virtual calls are per tile or per
// pass, never per sample.
#pragma once

#include <cstdint>
#include <memory>

#include <nlohmann/json.hpp>

#include "engine/film/film.h"
#include "engine/scene/scene.h"

namespace haze {

class TableSet;

struct Tile {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // half-open pixel rectangle
  int index = 0;                       // position in the pass's fixed tile order
};

/// What an integrator keeps per in-flight pass (light paths, photons, ...).
class PassState {
 public:
  virtual ~PassState() = default;
};

/// Settings every integrator shares.
struct RenderSettings {
  uint64_t seed = 1;
  FilmLayout layout;
  int min_order = 0;   // only paths with this many volume events or more contribute
  int max_order = -1;  // ... and at most this many (-1: no limit)
  int tile_size = 16;  // the pipeline's tiles: tile_size^2 pixels, row-major order
  // Multiple-scattering tables of the scene's media, for integrators whose
  // registry entry sets uses_ms_tables (built by the job's tables stage).
  const TableSet* tables = nullptr;
  int NumTiles() const {
    return ((layout.width() + tile_size - 1) / tile_size) * ((layout.height() + tile_size - 1) / tile_size);
  }
};

class Integrator {
 public:
  Integrator(const Scene& scene, const RenderSettings& settings) : scene_(scene), settings_(settings) {}
  virtual ~Integrator() = default;
  Integrator(const Integrator&) = delete;
  Integrator& operator=(const Integrator&) = delete;

  virtual bool HasLightPass() const { return false; }
  virtual std::unique_ptr<PassState> CreatePassState() const { return nullptr; }
  /// Runs before the gather of a pass; may use parallelism inside.
  virtual void LightPass(int64_t pass, PassState* state) const {}
  /// Adds this pass's estimates for the pixels of one tile.
  virtual void RenderTile(const Tile& tile, int64_t pass, const PassState* state, PassImage& image) const = 0;
  /// Serial, after all tiles of the pass; passes arrive in any order here.
  virtual void FinishPass(int64_t pass, PassState* state, PassImage& image) const {}
  /// What the integrator measured over the passes so far (upbp: the peak
  /// memory of a pass), for the sidecar's "integrator_stats"; null: nothing.
  virtual nlohmann::json Stats() const { return nullptr; }

  const Scene& scene() const { return scene_; }
  const RenderSettings& settings() const { return settings_; }
  bool OrderInRange(int order) const {
    return order >= settings_.min_order && (settings_.max_order < 0 || order <= settings_.max_order);
  }
  bool OrderBeyondRange(int order) const { return settings_.max_order >= 0 && order > settings_.max_order; }

 protected:
  const Scene& scene_;
  RenderSettings settings_;
};

}  // namespace haze
