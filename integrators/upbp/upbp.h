// upbp: unified points, beams and paths (Krivanek et al. 2014). Parameters
// and the method are documented at the top of upbp.cpp; the extended MIS in
// upbp_mis.h.
#pragma once

#include <atomic>
#include <vector>

#include "integrators/common/subpath.h"
#include "integrators/integrator.h"
#include "integrators/registry.h"
#include "integrators/upbp/box_bvh.h"
#include "integrators/upbp/point_grid.h"
#include "integrators/upbp/upbp_mis.h"

namespace haze {

/// What one pass's light paths leave for the gather: their vertices (for
/// connections and as photon points), their medium pieces (photon beams),
/// the light-tracing splats, and the search structures over them.
struct UpbpPassState final : PassState {
  struct Chunk {  // the light paths of one chunk, filled in parallel
    std::vector<PathVertex> vertices;
    std::vector<uint32_t> path_begin;  // per path of the chunk: first vertex (chunk-local)
    std::vector<WalkPiece> pieces;
    std::vector<uint32_t> piece_path;  // per piece: the path (global index)
    struct Splat {                     // light tracing (bpt's t = 1)
      int pixel, order;
      RGB value;
    };
    std::vector<Splat> splats;
  };
  std::vector<Chunk> chunks;
  // Concatenated in chunk order (independent of the thread count).
  std::vector<PathVertex> vertices;
  std::vector<uint32_t> path_begin;   // light paths + 1 entries
  std::vector<uint32_t> vertex_path;  // per vertex: its light path
  std::vector<WalkPiece> beams;       // photon beams (pieces of the first beam_paths paths)
  std::vector<uint32_t> beam_path;    // per beam: its light path
  // Photon points: vertex indices of medium and of non-specular surface vertices.
  std::vector<uint32_t> medium_photons, surface_photons;
  std::vector<Vec3> medium_positions, surface_positions;
  // Beam sub-segments for the BVH: beam index and [t0, t1) along it.
  struct BeamChunk {
    uint32_t beam;
    float t0, t1;
  };
  std::vector<BeamChunk> beam_chunks;
  PointGrid medium_grid, surface_grid;
  BoxBvh photon_bvh, beam_bvh;
  // This pass's radii (progressive reduction) and MIS factors.
  double r_surf = 0, r_pp3d = 0, r_pb2d = 0, r_bb1d = 0;
  upbp::MisSettings mis;
  size_t memory_bytes = 0;
};

class UpbpIntegrator final : public Integrator {
 public:
  UpbpIntegrator(const Scene& scene, const RenderSettings& settings, const IntegratorParams& params);
  static std::vector<ParamSpec> Params();
  /// The debug layers' names, one per estimator ("upbp.bpt", ...).
  static std::vector<std::string> DebugLayers();

  bool HasLightPass() const override { return true; }
  std::unique_ptr<PassState> CreatePassState() const override;
  void LightPass(int64_t pass, PassState* state) const override;
  void RenderTile(const Tile& tile, int64_t pass, const PassState* state, PassImage& image) const override;
  void FinishPass(int64_t pass, PassState* state, PassImage& image) const override;

  /// Peak bytes, photon points and beams of a pass so far.
  nlohmann::json Stats() const override;
  int light_paths() const { return light_paths_; }

 private:
  using Vertex = PathVertex;
  struct MisScratch {  // the full path of one estimate, as MIS sees it
    std::vector<upbp::MisVertex> mis;
    std::vector<Vec3> pos;
  };
  struct CameraScratch {
    std::vector<Vertex> camera;
    std::vector<WalkPiece> pieces;
    MisScratch mis;
  };
  void TraceLightChunk(int64_t pass, int chunk, UpbpPassState& s) const;
  void BuildSearchStructures(UpbpPassState& s) const;
  void TracePixel(int pixel, double x, double y, int64_t pass, const UpbpPassState& s, CameraScratch& scratch,
                  PassImage& image) const;
  // The techniques, each adding its MIS-weighted estimates for one camera subpath.
  void Connect(int pixel, const UpbpPassState& s, uint32_t light_path, CameraScratch& scratch, Rng& rng,
               PassImage& image) const;
  void LightTrace(const upbp::MisSettings& settings, const Vertex* light, int num_light,
                  std::vector<UpbpPassState::Chunk::Splat>& out, MisScratch& scratch) const;
  void MergePoints(int pixel, const UpbpPassState& s, CameraScratch& scratch, PassImage& image) const;
  void MergeQueryBeams(int pixel, const UpbpPassState& s, CameraScratch& scratch, PassImage& image) const;

  /// Light path `path`'s vertices (and their count).
  const Vertex* LightPath(const UpbpPassState& s, uint32_t path, int* count = nullptr) const;
  double Weight(MisScratch& m, upbp::Technique t, const upbp::MisSettings& settings) const;
  void Add(PassImage& image, int pixel, int order, const RGB& value, upbp::Estimator e) const;

  int max_depth_;
  unsigned estimators_;
  double mis_exponent_;
  double radius_surf_, radius_pp3d_, radius_pb2d_, radius_bb1d_;  // initial, absolute
  double radius_alpha_;
  int light_paths_, beam_paths_;
  bool short_photon_beams_, short_query_beams_;
  bool debug_layers_;
  double scene_radius_;
  SubpathSampler sampler_;
  // Peaks over the passes so far (passes may overlap: atomics).
  mutable std::atomic<uint64_t> peak_bytes_{0}, peak_photons_{0}, peak_beams_{0};
};

}  // namespace haze
