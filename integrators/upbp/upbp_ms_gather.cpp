#include "integrators/upbp/upbp_ms_gather.h"

#include <cmath>

#include "integrators/vrl/vrl_sampling.h"

namespace haze {

RGB EstimateMsPoint(const MsMediumTables& tables, const Vec3& p, const Vec3& w, const RGB& power,
                    const Vec3& o, const Vec3& d, double tmax, double u_pick, double u_t,
                    const SegmentBoundaries* boundaries, const SourcePlane* plane) {
  const TruncatedExpSampler ex(tables.sigma_t.Average(), tmax);
  const EquiangularSampler eq(o, d, 0, tmax, p);
  const bool use_ex = ex.valid(), use_eq = eq.valid();
  if (!use_ex && !use_eq) return RGB(0);
  const bool pick_ex = use_ex && (!use_eq || u_pick < 0.5);
  const double t = pick_ex ? ex.Sample(u_t) : eq.Sample(u_t);
  if (!std::isfinite(t)) return RGB(0);
  const double pdf = use_ex && use_eq ? 0.5 * (ex.Pdf(t) + eq.Pdf(t)) : (use_ex ? ex.Pdf(t) : eq.Pdf(t));
  if (!(pdf > 0)) return RGB(0);
  const Vec3 x = o + d * t;
  const LookupBoundary b = BoundaryForLookup(tables.boundary, plane, boundaries, x, t);
  const RGB s = AttenuatedLookups(tables, t, [&](const MsTable& table, double sigma, int c) {
    return BoundedPointLookup(table, sigma, p, w, x, -d, b.mode, b.point, *b.model, c);
  });
  return s * power / pdf;
}

}  // namespace haze
