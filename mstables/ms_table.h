// A multiple-scattering table (PHYSICS.md, "The two tables") and its
// lookups. In optical units (sigma_t = 1) the table stores the in-scattered
// source term S_m(rho, z, w_o) of orders >= m (the camera-side event
// counts) around one of two unit sources with axis +z:
//   kPoint:   a scattering event at the origin of a photon arriving along
//             +z, unit weight after the event (P_m);
//   kSegment: a semi-infinite ray of unit power from the origin along +z,
//             attenuated as exp(-s), scattering along its length (R_m).
// Lookups rescale to sigma_t: S(x) = sigma_t^3 S^(sigma_t x) for both
// sources of unit power (radiance scales as sigma_t^2, S = sigma_s times the
// in-scattered radiance adds one more factor).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/core/math.h"
#include "mstables/table_grid.h"

namespace haze {

/// Everything that defines a table's contents (the cache key hashes it).
struct TableDefinition {
  SourceType source = SourceType::kPoint;
  double albedo = 0.99;
  double g = 0;
  int min_order = 3;  // m: orders >= m are stored
  TableGrid grid;
  int64_t photons = 1 << 20;
  uint64_t seed = 1;
};

struct TableBuildStats {
  double inside_integral = 0;     // integral of S over the table's domain
  double outside_integral = 0;    // ... of the field beyond the extent (tracked)
  double dropped_integral = 0;    // expected remainder of photons stopped far out
  double total_se = 0;            // standard error of inside + outside + dropped (spread over blocks)
  double relative_error = 0;      // RMS standard error / RMS value over all entries
  std::vector<float> cell_error;  // per cell: RMS standard error of its entries (stored units)
  double seconds = 0;
};

class MsTable {
 public:
  MsTable() = default;
  MsTable(const TableDefinition& def, std::vector<float> values);

  const TableDefinition& definition() const { return def_; }
  const std::vector<float>& values() const { return values_; }

  /// S in optical units at (rho, z) for direction (cos theta, phi in [0, pi])
  /// in the local frame; quadrilinear between cell centres, never negative; 0 beyond the
  /// extent.
  double Evaluate(double rho, double z, double cos_theta, double phi) const;

  /// S at x toward w_o for a source at p with unit axis d (the direction the
  /// photon arrived in, or the ray's direction), in a medium of extinction
  /// sigma_t. Point: per unit weight after the event; segment: per unit
  /// power of a ray starting at p.
  double Lookup(const Vec3& p, const Vec3& d, double sigma_t, const Vec3& x, const Vec3& w_o) const;
  /// A finite segment from p along d of length `length` (segment tables):
  /// R(x) - exp(-sigma_t length) R(x - length d), by linearity.
  double LookupSegment(const Vec3& p, const Vec3& d, double length, double sigma_t, const Vec3& x,
                       const Vec3& w_o) const;

 private:
  double At(int ir, int iz, int ic, int ip) const { return values_[def_.grid.Index(ir, iz, ic, ip)]; }
  TableDefinition def_;
  std::vector<float> values_;  // SingularFactor * S: node values at cell centres (cell_averages.h)
};

/// atan2(y, x) for y >= 0, in [0, pi], to about 1e-5 rad (the lookups'
/// azimuth).
double AtanNonNegative(double y, double x);

/// Closed forms the tables must satisfy: the integral of P_m over all space
/// and directions is albedo^(m-1) / (1 - albedo), of R_m albedo^m / (1 - albedo).
double ExpectedIntegral(const TableDefinition& def);

}  // namespace haze
