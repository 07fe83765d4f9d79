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

/// Offset for leaving a surface at p, scaled with the magnitude of p so that
/// float-precision triangle hits from Embree are cleared robustly.
inline double SurfaceEpsilon(const Vec3& p) {
  return 1e-6 * (1.0 + std::max(std::abs(p.x), std::max(std::abs(p.y), std::abs(p.z))));
}

/// Origin for a ray leaving a surface point with normal n toward direction d.
inline Vec3 OffsetRayOrigin(const Vec3& p, const Vec3& n, const Vec3& d) {
  const double eps = SurfaceEpsilon(p);
  return Dot(n, d) >= 0 ? p + n * eps : p - n * eps;
}

}  // namespace haze
