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

/// Length of a shadow ray from `origin` to just short of the surface point p
/// with normal n. The end is pulled off the surface along its normal, so the
/// gap measured along the ray grows as 1/cos of the incidence, like the
/// error of a float triangle hit does: grazing connections stay unoccluded
/// by the very surface they aim at.
/// The float error of that hit also grows with the ray's length, hence the
/// second term.
inline double ShadowRayLength(const Vec3& origin, const Vec3& p, const Vec3& n) {
  const double length = Length(p - origin);
  const double eps = SurfaceEpsilon(p) + 1e-5 * length;
  return Length((Dot(n, origin - p) >= 0 ? p + n * eps : p - n * eps) - origin);
}

}  // namespace haze
