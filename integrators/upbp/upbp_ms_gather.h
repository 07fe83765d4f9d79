// The table part of upbp_ms (PHYSICS.md, "How integrators use them"): the
// multiple scattering of orders >= m that a light path's first medium event
// (a photon point with its incoming direction) sends onto a camera-ray
// segment, from the point table P_m.
#pragma once

#include <vector>

#include "integrators/common/ms_tables.h"

namespace haze {

/// The point tables of every medium (CollectMsTables for upbp_ms).
inline std::vector<MsMediumTables> CollectPointTables(const Scene& scene, const TableSet& tables, int m,
                                                      MsBoundary boundary) {
  return CollectMsTables(scene, tables, m, boundary, SourceType::kPoint, "upbp_ms");
}

/// Estimate of the 1D integral over t in [0, tmax) (tmax may be infinite) of
///   Tr(t) * S(o + t d, -d),
/// Tr = exp(-sigma_t t) along the camera ray (unit d) and S the in-scattered
/// source term toward the camera of a scattering event at p of a photon that
/// arrived along unit w with throughput `power` after the event, in the same
/// medium: S = power * P(x) per channel, corrected for a boundary
/// (tables.boundary): the source's own plane (`plane`: where its flight
/// entered the medium; BoundaryFor tilts it toward x's nearest boundary), or
/// without one the boundary nearest x (`boundaries`: the camera segment's
/// prepared planes, else exact queries).
/// One sample of t from a one-sample MIS mixture (balance heuristic) of
/// truncated exponential sampling of Tr and equiangular sampling about p
/// (the field peaks at the source); u_pick picks the strategy, u_t the
/// distance. Unbiased with respect to the table; camera throughput not
/// included.
RGB EstimateMsPoint(const MsMediumTables& tables, const Vec3& p, const Vec3& w, const RGB& power,
                    const Vec3& o, const Vec3& d, double tmax, double u_pick, double u_t,
                    const SegmentBoundaries* boundaries = nullptr, const SourcePlane* plane = nullptr);

}  // namespace haze
