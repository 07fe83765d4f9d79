#include "integrators/vrl/vrl_ms_gather.h"

#include <cmath>

#include "integrators/vrl/vrl_sampling.h"

namespace haze {

namespace {
// Parameter on the line p + v w of its closest approach to the line o + t d;
// NaN for (nearly) parallel lines.
double ClosestOnSegmentLine(const Vec3& p, const Vec3& w, const Vec3& o, const Vec3& d) {
  const Vec3 op = p - o;
  const Vec3 dp = op - d * Dot(op, d);  // components perpendicular to the camera line
  const Vec3 wp = w - d * Dot(w, d);
  const double sin2 = LengthSquared(wp);
  return sin2 < 1e-12 ? std::nan("") : -Dot(dp, wp) / sin2;
}
}  // namespace

RGB EstimateMsSegment(const MsMediumTables& tables, const Vec3& p, const Vec3& w, double chord,
                      const RGB& power, const Vec3& o, const Vec3& d, double tmax, double u_pick, double u_t,
                      double u_far, const SegmentBoundaries* boundaries, const SourcePlane* plane) {
  // The integrand is Tr(t) (steep over a mean free path from the ray's
  // start) times S, which falls off away from the source, most steeply
  // near the segment's start (S ~ exp(-sigma_t v) along it) and, for m >= 3,
  // only logarithmically toward its line. Exponential sampling covers the
  // first, equiangular about the start the point-like part, equiangular
  // about the closest point a camera ray that passes the segment further on.
  const TruncatedExpSampler ex(tables.sigma_t.Average(), tmax);
  const EquiangularSampler eq_start(o, d, 0, tmax, p);
  const double v0 = ClosestOnSegmentLine(p, w, o, d);
  const bool has_closest = std::isfinite(v0) && v0 > 0;
  const EquiangularSampler eq_near(o, d, 0, tmax, p + w * (has_closest ? std::min(v0, chord) : 0.0));
  const bool use[3] = {ex.valid(), eq_start.valid(), has_closest && eq_near.valid()};
  const int n = int(use[0]) + int(use[1]) + int(use[2]);
  if (n == 0) return RGB(0);
  int pick = std::min(n - 1, int(u_pick * n));
  int strategy = 0;
  for (; strategy < 3; ++strategy)
    if (use[strategy] && pick-- == 0) break;
  const double t = strategy == 0 ? ex.Sample(u_t) : (strategy == 1 ? eq_start : eq_near).Sample(u_t);
  if (!std::isfinite(t)) return RGB(0);
  const double pdf =
      ((use[0] ? ex.Pdf(t) : 0.0) + (use[1] ? eq_start.Pdf(t) : 0.0) + (use[2] ? eq_near.Pdf(t) : 0.0)) / n;
  if (!(pdf > 0)) return RGB(0);
  const Vec3 x = o + d * t;
  const LookupBoundary b = BoundaryForLookup(tables.boundary, plane, boundaries, x, t);
  const RGB s = AttenuatedLookups(tables, t, [&](const MsTable& table, double sigma, int c) {
    return BoundedSegmentLookup(table, sigma, p, w, chord, x, -d, b.mode, b.point, *b.model, c, u_far);
  });
  return s * power / pdf;
}

}  // namespace haze
