// The half-space correction of the segment tables' field
// (ms_boundary = halfspace; PHYSICS.md "Where tables are wrong").
//
// The image rule (a negative source mirrored across an extrapolated
// boundary) makes an unbounded medium's field nearly right near an
// index-matched boundary, to a few per cent that depend on albedo and g,
// and a dielectric boundary also reflects part of the escaping light back
// in (internal reflection: about 60 % of a diffuse flux at IOR 1.5), which
// no image of the unbounded field models. This factor measures both at
// once: a photon tracer with the segment table's source (a ray entering at
// normal incidence along +z, attenuated as exp(-s)) tallies the laterally
// integrated in-scattered source term of orders >= m, S(z, mu) at depth z
// with mu the cosine of w_o to the inward normal, in a half-space (depth
// z >= 0 below a flat boundary of relative IOR eta, reflecting by Fresnel:
// S_eta) and, with the same random numbers, in an unbounded medium, where
// the image rule's field S_image(z, mu) = S(z, mu) - S(-2 z_b - z, -mu) is
// read off (z_b = 2 D, the rule with A = 1 that the halfspace lookups use).
// Flights that start at a reflection are not tallied (unless `reflected`):
// light whose last interaction before the camera-side event is the boundary
// is vrl_ms's surface branch, rendered exactly, so S_eta counts only the
// volume-to-volume light. upbp_ms has no such branch and tallies them. The gain G(z, mu) = S_eta / S_image
// multiplies the image-corrected lookup.
//
// It is exact for the geometry it was traced in (a wide slab lit and seen
// at normal incidence, up to the table's own discretisation) and an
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
  // Also tally the flights that start at a reflection (light whose last
  // interaction before the camera-side event is the boundary), for table
  // methods without a surface branch that renders them (upbp_ms).
  bool reflected = false;
};

class HalfspaceGain {
 public:
  HalfspaceGain() = default;
  /// Throws std::invalid_argument for an albedo outside (0, 1), |g| >= 1,
  /// m < 2, eta <= 0, or a non-positive extent, grid or photon count.
  explicit HalfspaceGain(const HalfspaceGainDefinition& def);
  /// A gain traced earlier (a cache file, gain_file.h): `gain` is
  /// [depth][mu]. Throws std::invalid_argument if the definition is invalid
  /// or the values do not fit it (size, or a value not finite and > 0).
  HalfspaceGain(const HalfspaceGainDefinition& def, std::vector<float> gain, double relative_error,
                double seconds);

  const HalfspaceGainDefinition& definition() const { return def_; }
  /// G at optical depth `depth` below the boundary, for w_o with cosine
  /// `mu_inward` to the inward normal; bilinear between cell centres,
  /// clamped at the ends.
  double Evaluate(double depth, double mu_inward) const;
  /// RMS over cells, weighted by the field S_eta, of the standard error of G
  /// (from the spread of 8 photon blocks), relative to G.
  double relative_error() const { return relative_error_; }
  double seconds() const { return seconds_; }
  const std::vector<float>& values() const { return gain_; }

 private:
  HalfspaceGainDefinition def_;
  std::vector<float> gain_;  // [depth][mu]
  double relative_error_ = 0;
  double seconds_ = 0;
};

/// The image rule's extrapolation distance z_b = 2 D in mean free paths
/// with A = 1 (D = 1 / (3 (1 - albedo g))): the one the gain is relative to.
double HalfspaceImageDistance(double albedo, double g);

/// Diffuse (hemispherically averaged) Fresnel reflectance of a boundary seen
/// from inside a medium of relative IOR eta (the polynomial fits of Egan and
/// Hilgeman 1973, as used by Jensen et al. 2001, eq. 5 for eta > 1).
double DiffuseFresnelReflectance(double eta);

}  // namespace haze
