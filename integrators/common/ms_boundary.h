// Boundary-aware table lookups (parameter ms_boundary of every table
// method; PHYSICS.md "Where tables are wrong"). The tables hold the field of
// an unbounded medium; near the surface of a finite one that counts light
// which would have left, and misses light a dielectric reflects back in.
// Each lookup treats the surface as a plane with outward normal n: the
// tangent plane where the source starts, for sources on the surface
// (SourcePlane), else the one through the boundary point q of x's medium
// nearest x (Accel::ClosestBoundary: exact for spheres, an Embree point
// query for meshes). Measurements: docs/ms-boundary.md.
//
//   none       S(x) from the source as is (the published method).
//   image      S(x) - S'(x), S' the field of the source mirrored (position
//              and axis) across the extrapolated boundary at z_b = 2 A D
//              outside the surface; D = 1 / (3 sigma_t (1 - albedo g)),
//              A = (1 + F_dr) / (1 - F_dr) with F_dr the diffuse internal
//              Fresnel reflectance of a dielectric boundary (1 for others).
//              The classical rule of diffusion theory (Farrell et al. 1992;
//              Jensen et al. 2001, eq. 6), applied to the table's field.
//   halfspace  the image rule with A = 1, times the half-space gain
//              G(depth, mu) of the boundary's IOR (1 for index-matched
//              ones): the traced half-space field over the image rule's,
//              from the tables stage (mstables/halfspace_gain.h). It
//              corrects the rule's own error and adds internal reflection.
//
// The image's field is subtracted without clamping: each image point is
// farther from x than its source point, so the difference is positive but
// for the table's anisotropy and the plane's failure across thin parts, and
// an unclamped difference keeps the far-end roulette unbiased.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "engine/core/rgb.h"
#include "engine/scene/scene.h"
#include "mstables/halfspace_gain.h"
#include "mstables/ms_table.h"

namespace haze {

class TableSet;

enum class MsBoundary { kNone, kImage, kHalfspace };

/// From the parameter's value ("none", "image", "halfspace"); throws
/// std::invalid_argument otherwise.
MsBoundary ParseMsBoundary(const std::string& name);

/// How lookups near one boundary shape of a medium are corrected.
struct BoundaryModel {
  RGB z_b;                                     // extrapolation distance per channel, scene units
  std::array<const HalfspaceGain*, 3> gain{};  // halfspace: per channel
  bool holds = false;                          // the shape holds the context's medium
};

/// The boundary side of one medium's lookups.
struct MsBoundaryContext {
  MsBoundary mode = MsBoundary::kNone;
  const Accel* accel = nullptr;
  int medium = -1;                    // lookups query the shapes holding it
  bool exact = true;                  // only spheres hold it: one analytic query per lookup
  std::vector<BoundaryModel> shapes;  // by shape index (unused for shapes not holding it)
};

/// Boundary planes along one camera segment o + t d, t in [0, tmax), for
/// media held by meshes, where an Embree point query (~0.4 us) costs more
/// than the lookups it corrects: kPoints queries at the centres of equal
/// parts of the segment, shared by every lookup on it (all VRLs). A lookup
/// at t takes the plane of the nearest point in t and its own distance to
/// it: exact on flat faces, an approximation near edges.
struct SegmentBoundaries {
  static constexpr int kPoints = 16;
  double dt = 0;
  int n = 0;  // 0: not prepared (exact queries)
  BoundaryPoint at[kPoints];
  bool found[kPoints] = {};
};

/// Fills `out` for the segment unless the context is exact, off, or tmax is
/// not finite (then out->n = 0).
void PrepareSegmentBoundaries(const MsBoundaryContext& ctx, const Vec3& o, const Vec3& d, double tmax,
                              SegmentBoundaries* out);

/// The boundary point for the lookup at x = o + t d: an exact query, or the
/// segment's cached plane when `segment` is prepared. False: no boundary.
bool BoundaryNear(const MsBoundaryContext& ctx, const SegmentBoundaries* segment, const Vec3& x, double t,
                  BoundaryPoint* b);

/// A source's own boundary plane: the surface point it starts at, the
/// normal there pointing out of its medium, the shape.
struct SourcePlane {
  Vec3 p, n;
  int shape = -1;
};

/// The plane a lookup at x uses. Without a source plane (or one of a shape
/// not holding the context's medium): BoundaryNear's. With one, the plane
/// through the source's start s that puts x at its own depth below the
/// boundary, tilted as little as that allows from the mean of the normals
/// at s and at x's nearest boundary point (the modified tangent plane of
/// the directional dipole, Frisvad et al. 2014): on a flat face the face's
/// plane, on a curved one neither point is pushed too deep. Images at the
/// light's entry are the classical dipole's (Jensen et al. 2001): the
/// escape near where the light entered dominates at high albedo.
bool BoundaryFor(const MsBoundaryContext& ctx, const SourcePlane* plane, const SegmentBoundaries* segment,
                 const Vec3& x, double t, BoundaryPoint* b);

/// What one lookup at x = o + t d corrects for: BoundaryFor's point and
/// the model of its shape, or mode none (the context's mode is none, or x
/// has no boundary).
struct LookupBoundary {
  MsBoundary mode = MsBoundary::kNone;
  BoundaryPoint point;
  const BoundaryModel* model = &kUnboundedModel;  // its shape's model (unread with mode none)
  static const BoundaryModel kUnboundedModel;
};
LookupBoundary BoundaryForLookup(const MsBoundaryContext& ctx, const SourcePlane* plane,
                                 const SegmentBoundaries* segment, const Vec3& x, double t);

/// The context of medium `medium` of `scene` for `mode`; halfspace needs
/// `tables` built with TableOptions::halfspace_gains (throws
/// std::invalid_argument if a dielectric boundary's gain is missing).
MsBoundaryContext MakeBoundaryContext(const Scene& scene, int medium, MsBoundary mode,
                                      const TableSet* tables);

/// The finite-segment lookup of table `table` (channel of extinction
/// sigma_t) for the source segment from p along unit w over `length`, at x
/// toward w_o, corrected for the boundary point `b` (of model `model`,
/// channel c) by `mode`. With a boundary, the segment's far-end terms are
/// taken by Russian roulette with the uniform u_far (unbiased); `none` is
/// MsTable::LookupSegment exactly.
double BoundedSegmentLookup(const MsTable& table, double sigma_t, const Vec3& p, const Vec3& w, double length,
                            const Vec3& x, const Vec3& w_o, MsBoundary mode, const BoundaryPoint& b,
                            const BoundaryModel& model, int c, double u_far);

/// The point-source lookup (point tables) of a source at p with axis w
/// (the photon's arrival direction), at x toward w_o, corrected by `mode`
/// as above: the image source is p and w mirrored across the extrapolated
/// plane. The half-space gain was traced for the segment source; applied
/// to a point source it is an approximation (the same depth and angle
/// profile, a source of different shape).
double BoundedPointLookup(const MsTable& table, double sigma_t, const Vec3& p, const Vec3& w, const Vec3& x,
                          const Vec3& w_o, MsBoundary mode, const BoundaryPoint& b,
                          const BoundaryModel& model, int c);

}  // namespace haze
