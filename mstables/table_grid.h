// The 4D layout of a multiple-scattering table (PHYSICS.md, "The two
// tables"): cylindrical position (rho, z) around the source axis and the
// direction w_o in the frame of the axis and the point, (cos theta, phi)
// with theta from the axis and phi from the radial direction. Mirror
// symmetry (phi -> -phi) keeps phi in [0, pi].
//
// Space is sampled non-uniformly, finer near the axis and the source:
// rho = extent * u^2 with u in [0, 1], z = extent * v |v| with v in [-1, 1],
// cells uniform in (u, v). Directions are uniform in (cos theta, phi), so
// every angular bin has the same solid angle. Values are stored at cell
// centres, as node values of the lookups' interpolant that keep each cell's
// integral (cell_averages.h), with the source singularity factored out
// (SingularFactor).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "engine/core/math.h"

namespace haze {

enum class SourceType { kPoint, kSegment };

struct TableGrid {
  int n_rho = 48, n_z = 96, n_cos = 24, n_phi = 12;
  double extent = 20;  // mean free paths: rho <= extent, |z| <= extent

  size_t num_cells() const { return size_t(n_rho) * size_t(n_z); }
  size_t num_dirs() const { return size_t(n_cos) * size_t(n_phi); }
  size_t size() const { return num_cells() * num_dirs(); }
  size_t Index(int ir, int iz, int ic, int ip) const {
    return ((size_t(ir) * size_t(n_z) + size_t(iz)) * size_t(n_cos) + size_t(ic)) * size_t(n_phi) +
           size_t(ip);
  }

  // Continuous grid coordinates (cell centres at integer + 0.5).
  double RhoCoord(double rho) const { return std::sqrt(rho / extent) * n_rho; }
  double ZCoord(double z) const {
    const double v = std::copysign(std::sqrt(std::abs(z) / extent), z);
    return (v + 1.0) * 0.5 * n_z;
  }
  double CosCoord(double cos_theta) const { return (cos_theta + 1.0) * 0.5 * n_cos; }
  double PhiCoord(double phi) const { return phi / kPi * n_phi; }

  // Cell boundaries.
  double RhoEdge(int i) const {
    const double u = double(i) / n_rho;
    return extent * u * u;
  }
  double ZEdge(int i) const {
    const double v = 2.0 * double(i) / n_z - 1.0;
    return extent * v * std::abs(v);
  }
  double CellVolume(int ir, int iz) const {
    const double r0 = RhoEdge(ir), r1 = RhoEdge(ir + 1);
    return kPi * (r1 * r1 - r0 * r0) * (ZEdge(iz + 1) - ZEdge(iz));
  }
  /// Solid angle of one (cos, phi) bin on one side of the mirror plane.
  double HalfBinSolidAngle() const { return (2.0 / n_cos) * (kPi / n_phi); }

  double RhoCentre(int i) const {
    const double u = (i + 0.5) / n_rho;
    return extent * u * u;
  }
  double ZCentre(int i) const {
    const double v = 2.0 * (i + 0.5) / n_z - 1.0;
    return extent * v * std::abs(v);
  }
  double CosCentre(int i) const { return 2.0 * (i + 0.5) / n_cos - 1.0; }
  double PhiCentre(int i) const { return kPi * (i + 0.5) / n_phi; }

  int RhoCell(double rho) const { return std::min(n_rho - 1, int(RhoCoord(rho))); }
  int ZCell(double z) const { return std::clamp(int(ZCoord(z)), 0, n_z - 1); }
  bool Inside(double rho, double z) const { return rho < extent && std::abs(z) < extent; }
};

/// The factor taken out of the stored field: stored = factor * S. A point
/// source's field of orders >= m diverges like r^-2 for m = 2 (uncollided
/// light) and r^-1 for m >= 3; a line source's like rho^-1 for m = 2 and
/// only logarithmically beyond.
inline double SingularFactor(SourceType type, int min_order, double rho, double z) {
  if (type == SourceType::kPoint) {
    const double r2 = rho * rho + z * z;
    return min_order <= 2 ? r2 : std::sqrt(r2);
  }
  return min_order <= 2 ? rho : 1.0;
}

}  // namespace haze
