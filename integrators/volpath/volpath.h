// volpath: unbiased volumetric path tracer — the reference for every other
// method on scenes it can render.
//
// Parameters (besides min_order / max_order):
//   max_depth  (int, -1)  maximum number of scattering events (surface and
//                         volume; index-matched boundaries do not count); -1: none
//   rr_depth   (int, 3)   events before Russian roulette starts
//   nee        (bool, true) next-event estimation; false: emission is found by
//                         BSDF/phase sampling alone (for debugging and tests)
//
// Free flights in chromatic media use one-sample spectral MIS (balance
// heuristic over channels, see integrators/common/media_sampling.h). Light
// sampling and BSDF/phase sampling of area lights are combined with the
// power heuristic; delta lights use next-event estimation only. Smooth
// dielectrics block shadow rays (light behind glass is reached by sampling).
#pragma once

#include <vector>

#include "engine/core/rng.h"
#include "engine/scene/medium_stack.h"
#include "integrators/integrator.h"
#include "integrators/registry.h"

namespace haze {

class VolPathIntegrator final : public Integrator {
 public:
  VolPathIntegrator(const Scene& scene, const RenderSettings& settings, const IntegratorParams& params);
  static std::vector<ParamSpec> Params();

  void RenderTile(const Tile& tile, int64_t pass, const PassState* state, PassImage& image) const override;

  /// One camera path through continuous image position (x, y); adds its
  /// contributions, by scattering order, to `pixel` of `image`.
  void TracePath(int pixel, double x, double y, Rng& rng, PassImage& image) const;

 private:
  /// Next-event estimate at a scattering vertex (medium when n is zero).
  RGB EstimateDirect(const Vec3& p, const Vec3& n, const Vec3& wo, const Material* material, double g,
                     const MediumStack& stack, Rng& rng) const;

  int max_depth_;
  int rr_depth_;
  bool nee_;
};

}  // namespace haze
