// lighttrace: particle tracing from the lights, every scattering vertex
// connected to the camera and splatted into the film (the BDPT strategies
// t = 1). Unbiased where the camera can see the vertices through index-matched
// boundaries; smooth dielectrics block the connection, so media behind glass
// need bdpt.
//
// Parameters (besides min_order / max_order):
//   max_depth (int, -1)  maximum scattering events (surface + volume); -1: none
//   rr_depth  (int, 3)   events before Russian roulette starts
//   paths     (int, -1)  light paths per pass; -1: one per pixel
//
// With a flux-meter camera (scene format, "camera") the paths are not
// connected to a camera: every path segment that crosses the meter toward
// its face adds the particle's power there, per unit meter area, so a pixel
// measures the irradiance on the meter (total reflectance or transmittance
// of a slab, with the meter above or below it).
//
// Light paths carry importance's adjoint: refraction does not scale them by
// 1/eta^2 (TransportMode::kImportance). A pass traces one light path per
// pixel; paths are traced in parallel in fixed chunks, and their splats are
// added in chunk order in FinishPass, so the image does not depend on the
// thread count.
#pragma once

#include <vector>

#include "engine/scene/medium_stack.h"
#include "integrators/integrator.h"
#include "integrators/registry.h"

namespace haze {

class LightTraceIntegrator final : public Integrator {
 public:
  LightTraceIntegrator(const Scene& scene, const RenderSettings& settings, const IntegratorParams& params);
  static std::vector<ParamSpec> Params();

  bool HasLightPass() const override { return true; }
  std::unique_ptr<PassState> CreatePassState() const override;
  void LightPass(int64_t pass, PassState* state) const override;
  void RenderTile(const Tile&, int64_t, const PassState*, PassImage&) const override {}
  void FinishPass(int64_t pass, PassState* state, PassImage& image) const override;

  struct Splat {
    int pixel;
    int order;
    RGB value;
  };

 private:
  void TracePath(int64_t pass, uint64_t path, std::vector<Splat>& splats) const;

  int max_depth_;
  int rr_depth_;
  int64_t paths_per_pass_;
  bool meter_;  // the camera is a flux meter
  Vec3 scene_center_;
  double scene_radius_;
  std::vector<MediumStack> light_stacks_;  // delta lights: the media around their origin
};

}  // namespace haze
