// The table part of vrl_ms (PHYSICS.md, "How integrators use them"): the
// multiple scattering of orders >= m that a k = 0 light-path segment sends
// onto a camera-ray segment, from the segment table R_m.
#pragma once

#include <array>

#include "engine/core/rgb.h"
#include "engine/scene/scene.h"
#include "integrators/common/ms_boundary.h"
#include "mstables/ms_table.h"

namespace haze {

class TableSet;

/// One medium's segment tables, per channel (null: the channel does not
/// scatter), and its extinction. `shared`: one table and one sigma_t serve
/// all channels (gray media), so a lookup is done once.
struct MsSegmentTables {
  std::array<const MsTable*, 3> table{};
  RGB sigma_t;
  bool shared = false;
  MsBoundaryContext boundary;  // ms_boundary (none for the camera's medium: unbounded)
  bool any() const { return table[0] || table[1] || table[2]; }
};

/// The tables of every medium of `scene` from `tables` (built for handover
/// order m) with boundary handling `boundary`; throws std::invalid_argument
/// if they are not segment tables of order m.
std::vector<MsSegmentTables> CollectSegmentTables(const Scene& scene, const TableSet& tables, int m,
                                                  MsBoundary boundary);

/// Estimate of the 1D integral over t in [0, tmax) (tmax may be infinite) of
///   Tr(t) * S(o + t d, -d),
/// Tr = exp(-sigma_t t) along the camera ray (unit d) and S the in-scattered
/// source term toward the camera of the finite source segment from p along
/// unit w over `chord` with power `power` at p, in the same medium:
/// S = power * [R(x) - exp(-sigma_t chord) R(x - chord w)] per channel,
/// corrected for the boundary nearest x (tables.boundary).
/// One sample of t from a one-sample MIS mixture (balance heuristic) of
/// truncated exponential sampling of Tr, and equiangular sampling about the
/// segment's start and about its point closest to the camera line;
/// u_pick picks the strategy and u_t the distance. Unbiased with respect to
/// the table; camera throughput not included.
/// u_far: the boundary lookups' roulette (ms_boundary.h). The boundary
/// plane: the source's own (`plane`, for a source starting at a surface),
/// else the one nearest x from `boundaries` (the camera segment's prepared
/// planes, meshes) or an exact query.
RGB EstimateMsSegment(const MsSegmentTables& tables, const Vec3& p, const Vec3& w, double chord,
                      const RGB& power, const Vec3& o, const Vec3& d, double tmax, double u_pick, double u_t,
                      double u_far = 0, const SegmentBoundaries* boundaries = nullptr,
                      const SourcePlane* plane = nullptr);

}  // namespace haze
