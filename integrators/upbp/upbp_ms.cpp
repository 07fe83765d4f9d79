// upbp_ms: upbp in tables mode (PHYSICS.md, "How integrators use them").
//
// UPBP renders the orders below the handover order m: every subpath stops
// past volume order m - 1 and every estimate of order >= m is left out (for
// m = 3, single and double scattering, so the light paths store their first
// and second medium events as photon points). The rest comes from the point
// table P_m (parameters ms_order = m, table_photons, table_tolerance,
// ms_boundary, ms_sources):
//  - sources: the first medium event of every light path (order 1, after
//    any surface interactions), with the direction the photon arrived in
//    and the path's throughput after the event, in a medium with tables;
//  - camera side: each medium piece of the camera subpath before its first
//    medium event (after any surface interactions: light that the media's
//    multiple scattering sends via a wall is the table's too) gathers, over
//    the whole piece to the next surface, ms_sources of the sources in its
//    medium, stratified over them (one uniform offset per piece, stride
//    n / ms_sources, each weighted by the stride), one 1D sample each
//    (EstimateMsPoint), so every light path of the pass is a candidate at
//    every pixel and the cost per camera piece stays fixed;
//  - the estimate, (1 / light_paths) sum over sources, goes to "color" and
//    "ms" (not to the upbp.<estimator> debug layers, which keep splitting
//    the orders below m).
// A path of order >= m is thus counted once: its first volume event is the
// source, its last the camera-side point on a piece without volume events
// before it. What the tables cannot know (the medium's boundary between the
// events, other media, surfaces between volume events) is their bias;
// ms_boundary corrects each lookup for the boundary nearest x (default
// halfspace). The camera's own medium is unbounded for the tables.
#include <algorithm>
#include <string>

#include "integrators/upbp/upbp.h"
#include "mstables/table_set.h"

namespace haze {

std::vector<ParamSpec> UpbpIntegrator::MsParams() {
  std::vector<ParamSpec> params = Params();
  params.push_back({"ms_sources",
                    ParamSpec::Type::kInt,
                    "64",
                    1,
                    1e6,
                    {},
                    "point-table sources (first medium events of light paths) each camera piece gathers"});
  return params;
}

void UpbpIntegrator::SetUpTables(const IntegratorParams& params) {
  tables_ = true;
  ms_order_ = params.Int("ms_order");
  ms_sources_ = params.Int("ms_sources");
  order_end_ = ms_order_;
  ms_on_ = TablePartOn(settings_, ms_order_, "upbp_ms");
  ms_tables_ =
      CollectPointTables(scene_, *settings_.tables, ms_order_, ParseMsBoundary(params.Choice("ms_boundary")));
}

void UpbpIntegrator::AddMsSource(const Vertex* path, int n, UpbpPassState::Chunk& chunk) const {
  for (int j = 1; j < n; ++j) {
    const Vertex& v = path[j];
    if (!v.is_medium()) continue;
    // Only the first medium event: later ones are the table's own field.
    if (!ms_tables_[size_t(v.medium)].any()) return;
    MsSource source{v.p, Normalize(v.p - path[j - 1].p), v.beta, v.medium, {}};
    // The surface the flight came from: the previous vertex, or an
    // index-matched boundary crossed since (no vertex of its own).
    SurfaceHit hit;
    const double back = Length(v.p - path[j - 1].p);
    if (scene_.Intersect(Ray{v.p, -source.w, back * (1 + 1e-9) + 1e-12}, &hit) &&
        scene_.shapes[size_t(hit.shape)].interior_medium == v.medium)
      source.entry = {hit.p, Dot(hit.n, source.w) < 0 ? hit.n : -hit.n, hit.shape};
    chunk.ms_sources.push_back(source);
    return;
  }
}

void UpbpIntegrator::GatherTables(int pixel, const UpbpPassState& s, CameraScratch& scratch, Rng& rng,
                                  PassImage& image) const {
  RGB sum;
  for (const WalkPiece& piece : scratch.pieces) {
    // Pieces after a camera-side medium event belong to paths counted there.
    if (scratch.camera[size_t(piece.vertex)].order != 0) continue;
    const MsMediumTables& tables = ms_tables_[size_t(piece.medium)];
    const std::vector<MsSource>& sources = s.ms_sources[size_t(piece.medium)];
    if (!tables.any() || sources.empty()) continue;
    SegmentBoundaries boundaries;
    PrepareSegmentBoundaries(tables.boundary, piece.o, piece.d, piece.t_end, &boundaries);
    const int n = int(sources.size());
    const int k = std::min(n, ms_sources_);
    const double stride = double(n) / k;  // 1 when every source is gathered
    const double offset = rng.Uniform();
    RGB piece_sum;
    for (int i = 0; i < k; ++i) {
      const MsSource& source = sources[size_t(std::min(n - 1, int((i + offset) * stride)))];
      const double u_pick = rng.Uniform(), u_t = rng.Uniform();
      piece_sum +=
          EstimateMsPoint(tables, source.p, source.w, source.power, piece.o, piece.d, piece.t_end, u_pick,
                          u_t, &boundaries, source.entry.shape >= 0 ? &source.entry : nullptr);
    }
    sum += piece.beta * piece_sum * (stride / double(light_paths_));
  }
  if (!sum.IsBlack()) image.AddTableContribution(pixel, sum);
}

}  // namespace haze
