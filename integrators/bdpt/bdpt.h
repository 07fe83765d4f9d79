// bdpt: volumetric bidirectional path tracing (Veach 1997, ch. 10;
// Lafortune & Willems 1996 for media), the unbiased reference for media
// behind smooth dielectrics lit by any light.
//
// Parameters (besides min_order / max_order):
//   max_depth (int, 32)   scattering events (surface + volume) per full path
//   rr_depth  (int, 8)    events on a subpath before Russian roulette starts
//   mis       (power)     power | balance | none (equal weights over the
//                         strategies that can sample the path; for debugging)
//   strategy_s, strategy_t (int, -1)  debugging: render only the strategies
//                         with s light / t camera vertices, unweighted (each
//                         one alone estimates its path class without bias)
//   mis_prefix (bool, true)  debug: false walks every connection's MIS ratios
//                         over the whole path (slower, same weights)
//
// Per pixel and pass: one camera subpath and one light subpath, connected
// by every strategy (s light vertices, t camera vertices): s = 0 (the camera
// path hits an emitter), s = 1 (next-event estimation), t = 1 (light
// tracing: splatted to the pixel the connection lands in), and s, t >= 2.
// Surface and medium vertices both connect; connections cross index-matched
// boundaries with transmittance, smooth dielectrics block them, and
// specular vertices are never connection ends. MIS weights follow Veach's
// ratio walk over area/volume-measure densities that include the free-flight
// densities of every segment in both directions (the one-sample spectral
// mixture: an event density at medium vertices, a pass probability through
// to surfaces), so in dense media a connection between nearby medium
// vertices yields to the free flight that samples them better. Beyond the
// two vertices next to a connection on either side the walk reads only the
// subpath's own densities: prefix sums per subpath make a weight O(1).
//
// Splats of the t = 1 strategy are kept per tile and added in tile order in
// FinishPass: the image does not depend on the thread count.
// Supported: perspective cameras; point, spot and area lights.
#pragma once

#include <vector>

#include "integrators/common/subpath.h"
#include "integrators/integrator.h"
#include "integrators/registry.h"

namespace haze {

class BdptIntegrator final : public Integrator {
 public:
  BdptIntegrator(const Scene& scene, const RenderSettings& settings, const IntegratorParams& params);
  static std::vector<ParamSpec> Params();

  std::unique_ptr<PassState> CreatePassState() const override;
  void RenderTile(const Tile& tile, int64_t pass, const PassState* state, PassImage& image) const override;
  void FinishPass(int64_t pass, PassState* state, PassImage& image) const override;

  enum class Mis { kPower, kBalance, kNone };

  struct Splat {
    int pixel;
    int order;
    RGB value;
  };

 private:
  using Vertex = PathVertex;
  struct Subpaths;
  void TracePixel(int pixel, double x, double y, int64_t pass, Subpaths& paths, PassImage& image,
                  std::vector<Splat>& splats) const;
  using ConnectionDensities = SubpathSampler::ConnectionDensities;
  double MisWeight(const Subpaths& paths, const Vertex* sampled, int s, int t,
                   const ConnectionDensities& conn) const;
  double Weight(const Subpaths& paths, const Vertex* sampled, int s, int t,
                const ConnectionDensities& conn) const;
  /// The heuristic's ratio of a vertex's densities (delta densities remapped to 1).
  double Ratio(double pdf_rev, double pdf_fwd) const;
  /// Prefix sums of the ratio walk over a subpath's vertices (MisWeight).
  void PrefixSums(const std::vector<Vertex>& path, bool light_side, std::vector<double>& out) const;

  int max_depth_;
  int only_s_, only_t_;  // -1: every strategy
  bool mis_prefix_;      // prefix sums for the ratio walk (else the full walk, for checking)
  Mis mis_;
  SubpathSampler sampler_;
};

}  // namespace haze
