// The table part of vrl_ms (PHYSICS.md, "How integrators use them"): the
// multiple scattering of orders >= m that a k = 0 light-path segment sends
// onto a camera-ray segment, from the segment table R_m.
#pragma once

#include <vector>

#include "integrators/common/ms_tables.h"

namespace haze {

/// The segment tables of every medium (CollectMsTables for vrl_ms).
inline std::vector<MsMediumTables> CollectSegmentTables(const Scene& scene, const TableSet& tables, int m,
                                                        MsBoundary boundary) {
  return CollectMsTables(scene, tables, m, boundary, SourceType::kSegment, "vrl_ms");
}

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
RGB EstimateMsSegment(const MsMediumTables& tables, const Vec3& p, const Vec3& w, double chord,
                      const RGB& power, const Vec3& o, const Vec3& d, double tmax, double u_pick, double u_t,
                      double u_far = 0, const SegmentBoundaries* boundaries = nullptr,
                      const SourcePlane* plane = nullptr);

}  // namespace haze
