// The Fresnel gain of a dielectric boundary for the segment tables' field
// (ms_boundary = halfspace; PHYSICS.md "Where tables are wrong").
//
// The image rule (a negative source mirrored across the extrapolated
// boundary) makes an unbounded medium's field right near an index-matched
// boundary, but a dielectric one reflects part of the escaping light back
// in (internal reflection: about 60 % of a diffuse flux at IOR 1.5), which
// no image of the unbounded field models. This factor measures it directly:
// a photon tracer in a half-space (optical units, depth z >= 0 below a flat
// boundary of relative IOR eta) with the segment table's source, a ray
// entering at normal incidence along +z and attenuated as exp(-s), tallies
// the laterally integrated in-scattered source term of orders >= m,
// S(z, mu) with mu the cosine of w_o to the inward normal, twice: with the
// boundary reflecting by Fresnel (S_eta) and with it letting everything out
// (S_1, the part of the same walks before their first reflection). Flights
// that start at a reflection are not tallied: light whose last interaction
// before the camera-side event is the boundary is the integrators' surface
// branch, rendered exactly, so S_eta counts only the volume-to-volume light
// that earlier reflections add. The gain G(z, mu) = S_eta / S_1 >= 1
// multiplies the image-corrected lookup.
//
// It is exact for the geometry it was traced in (a wide slab lit and seen
// at normal incidence, up to the image rule's own error) and an
// approximation elsewhere: it does not know the source's incidence, its
// distance from the boundary or the boundary's curvature.
#pragma once

#include <cstdint>
#include <vector>

namespace haze {

struct HalfspaceGainDefinition {
  double albedo = 0.99;
  double g = 0;
  int min_order = 3;
  double eta = 1.5;    // eta_inside / eta_outside of the boundary
  double extent = 16;  // deepest depth tallied, mean free paths
  int n_depth = 32;    // depth = extent * u^2, cells uniform in u
  int n_mu = 16;       // uniform in mu in [-1, 1]
  int64_t photons = int64_t(1) << 18;
  uint64_t seed = 1;
};

class HalfspaceGain {
 public:
  HalfspaceGain() = default;
  /// Throws std::invalid_argument for an albedo outside (0, 1), |g| >= 1,
  /// m < 2, eta <= 0, or a non-positive extent, grid or photon count.
  explicit HalfspaceGain(const HalfspaceGainDefinition& def);

  const HalfspaceGainDefinition& definition() const { return def_; }
  /// G at optical depth `depth` below the boundary, for w_o with cosine
  /// `mu_inward` to the inward normal; bilinear between cell centres,
  /// clamped at the ends.
  double Evaluate(double depth, double mu_inward) const;
  /// RMS over cells, weighted by the field S_1, of the standard error of G
  /// (from the spread of 8 photon blocks), relative to G.
  double relative_error() const { return relative_error_; }
  double seconds() const { return seconds_; }

 private:
  HalfspaceGainDefinition def_;
  std::vector<float> gain_;  // [depth][mu]
  double relative_error_ = 0;
  double seconds_ = 0;
};

/// Diffuse (hemispherically averaged) Fresnel reflectance of a boundary seen
/// from inside a medium of relative IOR eta (the polynomial fits of Egan and
/// Hilgeman 1973, as used by Jensen et al. 2001, eq. 5 for eta > 1).
double DiffuseFresnelReflectance(double eta);

}  // namespace haze
