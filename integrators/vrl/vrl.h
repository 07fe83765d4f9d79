// vrl: virtual ray lights (Novak et al. 2012), unbiased; vrl_ms: the same
// class in tables mode (VRL for orders < m, segment tables for >= m).
// Parameters and the method are documented at the top of vrl.cpp.
#pragma once

#include <vector>

#include "engine/core/rng.h"
#include "engine/scene/medium_stack.h"
#include "integrators/integrator.h"
#include "integrators/registry.h"
#include "integrators/vrl/vrl_ms_gather.h"

namespace haze {

/// One light-path segment inside a homogeneous medium: from o along unit d
/// over [0, length], the segment a free flight sampled from o (so the
/// transmittance along it is carried by its length, see vrl.cpp). power is
/// the light path's throughput at o, already divided by the paths per pass.
struct Vrl {
  Vec3 o;
  Vec3 d;
  double length = 0;
  RGB power;
  int medium = -1;
  int prior_events = 0;  // k: volume events on the light path before o
  double chord = kInf;   // distance from o to the next surface along d (the table source's extent)
  uint64_t id = 0;       // light path index << 32 | segment index: keys its gather uniforms
  // A VRL starting at a surface (light entering or reflected there): that
  // shape and its normal at o, pointing out of the VRL's medium (the table
  // part's boundary plane); shape -1 for VRLs starting at a volume event or
  // a light.
  Vec3 entry_n;
  int entry_shape = -1;
};

/// The VRLs of one pass, ordered by light-path index (chunks are filled in
/// parallel, then concatenated in order: independent of the thread count).
struct VrlPassState final : PassState {
  std::vector<std::vector<Vrl>> chunks;
  std::vector<Vrl> vrls;
};

class VrlIntegrator : public Integrator {
 public:
  /// tables: vrl_ms (needs settings.tables, built for params' ms_order, and
  /// a layout with the "ms" layer).
  VrlIntegrator(const Scene& scene, const RenderSettings& settings, const IntegratorParams& params,
                bool tables = false);
  static std::vector<ParamSpec> Params();
  /// vrl_ms: Params() plus the table part's own.
  static std::vector<ParamSpec> MsParams();

  bool HasLightPass() const override { return true; }
  std::unique_ptr<PassState> CreatePassState() const override;
  void LightPass(int64_t pass, PassState* state) const override;
  void RenderTile(const Tile& tile, int64_t pass, const PassState* state, PassImage& image) const override;

  /// Appends the VRLs of light path `path` of `pass` (its own Rng stream).
  void TraceLightPath(int64_t pass, uint64_t path, std::vector<Vrl>& out) const;

  /// One-sample estimate of a VRL's radiance toward the camera along the
  /// segment o + u d, u in [0, tmax) (tmax may be infinite), inside medium mc
  /// whose stack is `stack`: the joint sampling of sec. 4 with uniforms
  /// (u1, u2). Camera throughput not included; zero when occluded.
  RGB VrlContribution(const Vrl& vrl, const Vec3& o, const Vec3& d, double tmax, const Medium& mc,
                      const MediumStack& stack, double u1, double u2) const;

 protected:
  enum class Mode {
    kGather,     // camera prefix (camera and specular vertices only): media are gathered, not sampled
    kNoScatter,  // after a gathered single-scattering vertex: no volume event before the next surface
    kFree,       // volpath: free flights, NEE, phase and BSDF sampling
  };
  struct Walk {
    Ray ray;
    MediumStack stack;
    RGB beta{1.0};
    double eta_scale = 1;  // undoes the radiance 1/eta^2 factors for Russian roulette
    int order = 0, depth = 0;
    bool specular = true;  // MIS state of the last scattering vertex
    double scatter_pdf = 0;
    Vec3 last_vertex;
    Mode mode = Mode::kGather;
  };

  void TraceWalk(Walk w, int pixel, Rng& rng, const std::vector<Vrl>& vrls, PassImage& image) const;
  /// Everything a camera-prefix segment [0, tmax) in a medium receives.
  void GatherSegment(const Walk& w, double tmax, int pixel, Rng& rng, const std::vector<Vrl>& vrls,
                     PassImage& image) const;
  /// Next-event estimate toward light `light` with light-sample uniforms u.
  RGB EstimateDirect(const Vec3& p, const Vec3& n, const Vec3& wo, const Material* material, double g,
                     const MediumStack& stack, int light, Point2 u) const;
  void Add(PassImage& image, int pixel, int order, RGB value) const;

  /// Tables mode: does the light path still need segments after k events?
  bool NeedsSegments(int k) const { return !tables_ || k == 0 || k + 2 < ms_order_; }

  int max_depth_;
  int rr_depth_;
  int vrl_paths_;
  double clamp_;
  bool mnee_;  // a dielectric exists and the mnee parameter is on
  MediumStack camera_stack_;
  bool tables_ = false;                     // vrl_ms
  bool ms_on_ = false;                      // the order range covers the table part (orders >= m)
  int ms_order_ = 0;                        // m
  int ms_samples_ = 1;                      // samples of the table part per (camera segment, k = 0 VRL)
  std::vector<MsMediumTables> ms_tables_;  // per medium
  Vec3 scene_center_;
  double scene_radius_;
  std::vector<MediumStack> light_stacks_;  // delta lights: the media around their origin
};

}  // namespace haze
