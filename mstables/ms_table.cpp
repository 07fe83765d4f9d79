#include "mstables/ms_table.h"

#include <cmath>
#include <stdexcept>

namespace haze {

MsTable::MsTable(const TableDefinition& def, std::vector<float> values)
    : def_(def), values_(std::move(values)) {
  if (values_.size() != def_.grid.size())
    throw std::invalid_argument("MsTable: " + std::to_string(values_.size()) + " values for a grid of " +
                                std::to_string(def_.grid.size()));
}

namespace {
// Linear interpolation weights between cell centres along one axis; clamped
// at the ends (the field is even across the axis and the mirror plane, and
// flat enough at the other ends).
struct Axis {
  int i0, i1;
  double t;
};
inline Axis Interp(double coord, int n) {
  const double f = coord - 0.5;
  int i0 = int(std::floor(f));
  double t = f - i0;
  if (i0 < 0) {
    i0 = 0;
    t = 0;
  } else if (i0 >= n - 1) {
    i0 = n - 1;
    t = 0;
  }
  return {i0, std::min(i0 + 1, n - 1), t};
}
}  // namespace

double MsTable::Evaluate(double rho, double z, double cos_theta, double phi) const {
  const TableGrid& g = def_.grid;
  if (!g.Inside(rho, z)) return 0;
  const Axis ar = Interp(g.RhoCoord(rho), g.n_rho);
  const Axis az = Interp(g.ZCoord(z), g.n_z);
  const double cos_coord = g.CosCoord(cos_theta);
  const Axis ac = Interp(cos_coord, g.n_cos);
  const Axis ap = Interp(g.PhiCoord(phi), g.n_phi);
  // Between the outermost cos-bin centres and a pole, phi loses its
  // meaning (every phi is the same direction at the pole): blend the row
  // toward its phi average, linearly in cos, so the field is continuous
  // there. Without it, a direction along the source axis took the value of
  // one tilted 17 degrees toward or away from the axis, whichever phi said.
  const double pole = std::clamp(2 * std::max(0.5 - cos_coord, cos_coord - (g.n_cos - 0.5)), 0.0, 1.0);
  double sum = 0;
  for (int a = 0; a < 2; ++a) {
    const int ir = a ? ar.i1 : ar.i0;
    const double wr = a ? ar.t : 1 - ar.t;
    for (int b = 0; b < 2; ++b) {
      const int iz = b ? az.i1 : az.i0;
      const double wz = wr * (b ? az.t : 1 - az.t);
      const float* cell = &values_[g.Index(ir, iz, 0, 0)];
      for (int c = 0; c < 2; ++c) {
        const int ic = c ? ac.i1 : ac.i0;
        const double wc = wz * (c ? ac.t : 1 - ac.t);
        const float* row = cell + size_t(ic) * size_t(g.n_phi);
        double v = (1 - ap.t) * row[ap.i0] + ap.t * row[ap.i1];
        if (pole > 0) {
          double mean = 0;
          for (int ip = 0; ip < g.n_phi; ++ip) mean += row[ip];
          v += pole * (mean / g.n_phi - v);
        }
        sum += wc * v;
      }
    }
  }
  // Node values may dip below zero next to a steep rise or an empty cell
  // (cell_averages.h); a source term cannot.
  const double factor = SingularFactor(def_.source, def_.min_order, rho, z);
  return factor > 0 && sum > 0 ? sum / factor : 0;
}

double AtanNonNegative(double y, double x) {
  // atan2 for y >= 0: a degree-11 odd minimax polynomial for atan on [0, 1]
  // (max error about 1e-5 rad, far below a phi bin) and the octant
  // identities; a table lookup's phi coordinate does not need libm's
  // last bits, and std::atan2 was a fifth of the lookup.
  const double ax = std::abs(x);
  const bool swap = y > ax;
  const double den = swap ? y : ax;
  if (den == 0) return 0;
  const double t = (swap ? ax : y) / den;
  const double t2 = t * t;
  double a =
      t * (0.99997726 + t2 * (-0.33262347 +
                              t2 * (0.19354346 + t2 * (-0.11643287 + t2 * (0.05265332 + t2 * -0.01172120)))));
  if (swap) a = 0.5 * kPi - a;
  return x < 0 ? kPi - a : a;
}

double MsTable::Lookup(const Vec3& p, const Vec3& d, double sigma_t, const Vec3& x, const Vec3& w_o) const {
  const Vec3 v = (x - p) * sigma_t;  // optical units
  const double z = Dot(v, d);
  const Vec3 radial = v - d * z;
  const double rho = Length(radial);
  if (!def_.grid.Inside(rho, z)) return 0;  // before the angles: most image lookups end here
  const double cos_theta = std::clamp(Dot(w_o, d), -1.0, 1.0);
  // phi from the radial direction, unnormalised (atan2 is scale-free).
  const double phi =
      rho > 1e-12 ? AtanNonNegative(std::abs(Dot(w_o, Cross(d, radial))), Dot(w_o, radial)) : 0.0;
  // S per unit world length: sigma_t^3 for both sources (radiance scales as
  // sigma_t^2, S = sigma_s * the in-scattered radiance adds one more).
  return sigma_t * sigma_t * sigma_t * Evaluate(rho, z, cos_theta, phi);
}

double MsTable::LookupSegment(const Vec3& p, const Vec3& d, double length, double sigma_t, const Vec3& x,
                              const Vec3& w_o) const {
  const double far = std::exp(-sigma_t * length);
  const double near_part = Lookup(p, d, sigma_t, x, w_o);
  return far > 0 ? near_part - far * Lookup(p + d * length, d, sigma_t, x, w_o) : near_part;
}

double ExpectedIntegral(const TableDefinition& def) {
  const double a = def.albedo;
  const int power = def.source == SourceType::kPoint ? def.min_order - 1 : def.min_order;
  return std::pow(a, power) / (1 - a);
}

}  // namespace haze
