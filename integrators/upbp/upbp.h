// upbp: unified points, beams and paths (Krivanek et al. 2014); upbp_ms: the
// same class in tables mode (UPBP for orders < m, point tables sourced at the
// light paths' first medium events for >= m). Parameters and the method are
// documented at the top of upbp.cpp (tables mode: upbp_ms.cpp); the extended
// MIS in upbp_mis.h.
#pragma once

#include <atomic>
#include <vector>

#include "integrators/common/subpath.h"
#include "integrators/integrator.h"
#include "integrators/registry.h"
#include "integrators/upbp/box_bvh.h"
#include "integrators/upbp/point_grid.h"
#include "integrators/upbp/upbp_mis.h"
#include "integrators/upbp/upbp_ms_gather.h"

namespace haze {

/// upbp_ms: a point-table source, the first medium event of a light path:
/// where, the direction the photon arrived in, its throughput after the
/// event (the light path's vertex beta), and its medium. `entry`: the
/// surface point where the photon's last straight flight began (entering
/// the medium, or reflected inside it), the normal there pointing out of
/// the medium, its shape (-1: none, e.g. a light inside the medium): the
/// boundary plane of the source's lookups, as for vrl_ms's segments.
struct MsSource {
  Vec3 p, w;
  RGB power;
  int medium = -1;
  SourcePlane entry;
};

/// What one pass's light paths leave for the gather: their vertices (for
/// connections and as photon points), their medium pieces (photon beams),
/// the light-tracing splats, and the search structures over them.
struct UpbpPassState final : PassState {
  struct Chunk {  // the light paths of one chunk, filled in parallel
    std::vector<PathVertex> vertices;
    std::vector<double> prefix;        // per vertex: the MIS light prefix sum L_k (upbp_mis.h)
    std::vector<uint32_t> path_begin;  // per path of the chunk: first vertex (chunk-local)
    std::vector<WalkPiece> pieces;
    std::vector<uint32_t> piece_path;  // per piece: the path (global index)
    struct Splat {                     // light tracing (bpt's t = 1)
      int pixel, order;
      RGB value;
    };
    std::vector<Splat> splats;
    std::vector<MsSource> ms_sources;  // upbp_ms: in path order
  };
  std::vector<Chunk> chunks;
  // Concatenated in chunk order (independent of the thread count).
  std::vector<PathVertex> vertices;
  std::vector<double> light_prefix;   // per vertex: L_k of its light path (upbp_mis.h)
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
  std::vector<std::vector<MsSource>> ms_sources;  // upbp_ms: per medium, in path order
  PointGrid medium_grid, surface_grid;
  BoxBvh photon_bvh, beam_bvh;
  // This pass's radii (progressive reduction) and MIS factors.
  double r_surf = 0, r_pp3d = 0, r_pb2d = 0, r_bb1d = 0;
  upbp::MisSettings mis;
  size_t memory_bytes = 0;
};

class UpbpIntegrator final : public Integrator {
 public:
  /// tables: upbp_ms (needs settings.tables with point tables for params'
  /// ms_order, and a layout with the "ms" layer).
  UpbpIntegrator(const Scene& scene, const RenderSettings& settings, const IntegratorParams& params,
                 bool tables = false);
  static std::vector<ParamSpec> Params();
  /// upbp_ms: Params() plus the table part's own.
  static std::vector<ParamSpec> MsParams();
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
    // The prefix sums standing for the path's ends, and the window of
    // entries [lo, hi] MIS reads (the whole path without a prefix).
    upbp::MisPrefix prefix;
    int lo = 0, hi = -1;
  };
  struct CameraScratch {
    std::vector<Vertex> camera;
    std::vector<double> camera_prefix;  // C_t of the camera subpath at [t - 1]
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
                  const double* light_sums, std::vector<UpbpPassState::Chunk::Splat>& out,
                  MisScratch& scratch) const;
  void MergePoints(int pixel, const UpbpPassState& s, CameraScratch& scratch, PassImage& image) const;
  void MergeQueryBeams(int pixel, const UpbpPassState& s, CameraScratch& scratch, PassImage& image) const;
  // upbp_ms (upbp_ms.cpp): the table part's set-up, sources and camera side.
  void SetUpTables(const IntegratorParams& params);
  void AddMsSource(const Vertex* path, int n, UpbpPassState::Chunk& chunk) const;
  void GatherTables(int pixel, const UpbpPassState& s, CameraScratch& scratch, Rng& rng,
                    PassImage& image) const;
  /// Within the order range, and below m in tables mode (the tables carry the rest).
  bool InRange(int order) const { return OrderInRange(order) && order < order_end_; }

  /// Light path `path`'s vertices (and their count).
  const Vertex* LightPath(const UpbpPassState& s, uint32_t path, int* count = nullptr) const;
  /// Fills the MIS path of an estimate: light[0..nl) (its L_k in light_sums,
  /// or null), `gap` slots for a merged vertex the caller fills, then
  /// camera[nc-1..0] (its C_t in camera_sums, or null); with sums, only the
  /// window the prefix leaves is filled.
  void AssemblePath(const Vertex* light, int nl, const double* light_sums, const Vertex* camera, int nc,
                    const double* camera_sums, int gap, MisScratch& m) const;
  /// A light path's L_k (lig from LightPath), or null without prefix sums.
  const double* LightSums(const UpbpPassState& s, const Vertex* lig) const {
    return mis_prefix_ ? s.light_prefix.data() + (lig - s.vertices.data()) : nullptr;
  }
  const double* CameraSums(const CameraScratch& c) const {
    return mis_prefix_ ? c.camera_prefix.data() : nullptr;
  }
  /// The prefix sums of a subpath's vertices v[0..n) (L_k, or C_t at [t - 1]).
  static void PrefixSums(const Vertex* v, int n, bool light_side, const upbp::MisSettings& settings,
                         MisScratch& m, std::vector<double>& out);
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
  bool mis_prefix_;  // MIS over prefix sums (else the full walk per estimate, for checking)
  double scene_radius_;
  SubpathSampler sampler_;
  bool tables_ = false;                    // upbp_ms
  bool ms_on_ = false;                     // the order range covers the table part (orders >= m)
  int ms_order_ = 0;                       // m
  int ms_sources_ = 0;                     // sources each camera segment gathers
  int order_end_ = 1 << 30;                // orders >= this are not UPBP's (m in tables mode)
  std::vector<MsMediumTables> ms_tables_;  // per medium
  // Peaks over the passes so far (passes may overlap: atomics).
  mutable std::atomic<uint64_t> peak_bytes_{0}, peak_photons_{0}, peak_beams_{0}, peak_ms_sources_{0};
};

}  // namespace haze
