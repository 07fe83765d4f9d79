// Rays and surface hits shared by the accelerator and the integrators.
#pragma once

#include "engine/core/math.h"

namespace haze {

struct Ray {
  Vec3 o;
  Vec3 d;  // unit length
  double tmax = kInf;
  Vec3 At(double t) const { return o + d * t; }
};

struct SurfaceHit {
  double t = kInf;
  Vec3 p;  // hit point, recomputed in double precision
  Vec3 n;  // unit geometric normal as modelled: outward for closed shapes
  int shape = -1;
  int prim = -1;  // triangle index within the shape (0 for spheres)
};

/// Offset for leaving a surface at p, scaled with the magnitude of p. Embree
/// intersects triangles in float from a float-rounded origin; measured hit
/// distances err by up to ~1e-6 relative (several ulps), so the offset keeps
/// a margin of ten over that.
inline double SurfaceEpsilon(const Vec3& p) {
  return 1e-5 * (1.0 + std::max(std::abs(p.x), std::max(std::abs(p.y), std::abs(p.z))));
}

/// Origin for a ray leaving a surface point with normal n toward direction d.
inline Vec3 OffsetRayOrigin(const Vec3& p, const Vec3& n, const Vec3& d) {
  const double eps = SurfaceEpsilon(p);
  return Dot(n, d) >= 0 ? p + n * eps : p - n * eps;
}

/// The shadow ray from p0 to p1. Ends on surfaces (unit geometric normal n;
/// a zero n marks a medium vertex or a point light) are kept off them: the
/// origin by OffsetRayOrigin, the end pulled back along n1 by the surface
/// epsilon plus 1e-5 of the length (the float error of a triangle hit grows
/// with the ray's length). The ray is aimed at that pulled-back end, so the
/// gap measured along it grows as 1/cos of the incidence, like the hit error
/// does: grazing connections stay unoccluded by the surfaces they join.
/// (Keeping the direction p1 - p0 from the unoffset origin instead misses
/// the pulled-back end by the origin's offset / cos and let the lamp occlude
/// its own shadow rays from distant floor points.)
inline Ray ShadowRayBetween(const Vec3& p0, const Vec3& n0, const Vec3& p1, const Vec3& n1) {
  const Vec3 d01 = p1 - p0;
  const Vec3 origin = IsZero(n0) ? p0 : OffsetRayOrigin(p0, n0, d01);
  Vec3 end = p1;
  if (!IsZero(n1)) {
    const double eps = SurfaceEpsilon(p1) + 1e-5 * Length(d01);
    end = Dot(n1, d01) <= 0 ? p1 + n1 * eps : p1 - n1 * eps;
  }
  const Vec3 d = end - origin;
  const double length = Length(d);
  if (!(length > 0)) return Ray{origin, Normalize(d01), 0};
  return Ray{origin, d / length, length};
}

}  // namespace haze
