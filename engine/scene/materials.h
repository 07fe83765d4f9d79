// Surface materials and their BSDFs. A material is a small tagged struct and
// the BSDF routines switch on the tag: no virtual call per bounce.
//
// Directions: wo points toward the previous path vertex, wi toward the next
// one; both point away from the surface. n is the geometric normal as
// modelled (outward for closed shapes), not flipped.
#pragma once

#include <optional>
#include <string>

#include "engine/core/frame.h"
#include "engine/core/math.h"
#include "engine/core/rgb.h"
#include "engine/core/sampling.h"

namespace haze {

enum class MaterialType {
  kDiffuse,     // Lambertian, two-sided
  kDielectric,  // smooth interface, exact Fresnel; ior = eta_inside / eta_outside
  kMirror,      // perfect specular reflector
  kNull,        // index-matched boundary: no scattering, only a medium change
};

/// Camera paths carry radiance; light paths carry importance's adjoint. Only
/// radiance is scaled by 1/eta^2 at refraction (Veach 1997, sec. 5.2).
enum class TransportMode { kRadiance, kImportance };

struct Material {
  std::string name;
  MaterialType type = MaterialType::kDiffuse;
  RGB reflectance{0.5};  // diffuse albedo, or mirror tint
  double ior = 1.5;      // dielectric only
};

/// Unpolarised Fresnel reflectance of a smooth dielectric interface.
/// cos_i is the cosine on the incident side (sign tells the side, relative
/// to a normal that points to the eta_outside side); eta = eta_inside / eta_outside.
inline double FresnelDielectric(double cos_i, double eta) {
  cos_i = Clamp(cos_i, -1.0, 1.0);
  if (cos_i < 0) {  // incident from inside
    eta = 1.0 / eta;
    cos_i = -cos_i;
  }
  const double sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
  if (sin2_t >= 1.0) return 1.0;  // total internal reflection
  const double cos_t = SafeSqrt(1.0 - sin2_t);
  const double r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
  const double r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
  return 0.5 * (r_parl * r_parl + r_perp * r_perp);
}

/// Refracted direction of w (pointing away from the surface on the incident
/// side) through a normal n on the incident side; eta = eta_t / eta_i.
inline std::optional<Vec3> Refract(const Vec3& w, const Vec3& n, double eta) {
  const double cos_i = Dot(n, w);
  const double sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
  if (sin2_t >= 1.0) return std::nullopt;
  const double cos_t = SafeSqrt(1.0 - sin2_t);
  return Normalize(-w / eta + n * (cos_i / eta - cos_t));
}

struct BsdfSample {
  Vec3 wi;
  RGB weight;      // f * |cos(wi, n)| / pdf
  double pdf = 0;  // solid angle; for specular lobes the discrete lobe probability
  bool specular = false;
  bool transmitted = false;  // wi is on the other side of the surface than wo
};

inline bool IsSpecular(const Material& m) {
  return m.type == MaterialType::kDielectric || m.type == MaterialType::kMirror;
}

/// f(wo, wi) for the non-delta part (diffuse only; zero for specular materials).
inline RGB EvalBsdf(const Material& m, const Vec3& wo, const Vec3& wi, const Vec3& n) {
  if (m.type != MaterialType::kDiffuse) return RGB(0);
  // Two-sided Lambertian: reflection only, on whichever side wo is.
  if (Dot(wo, n) * Dot(wi, n) <= 0) return RGB(0);
  return m.reflectance * kInvPi;
}

/// Solid-angle density with which SampleBsdf produces wi (non-delta part).
inline double PdfBsdf(const Material& m, const Vec3& wo, const Vec3& wi, const Vec3& n) {
  if (m.type != MaterialType::kDiffuse) return 0;
  if (Dot(wo, n) * Dot(wi, n) <= 0) return 0;
  return std::abs(Dot(wi, n)) * kInvPi;
}

/// Samples wi given wo. u_lobe picks reflection vs refraction for dielectrics.
inline std::optional<BsdfSample> SampleBsdf(const Material& m, const Vec3& wo, const Vec3& n, double u_lobe,
                                            Point2 u, TransportMode mode) {
  const double cos_o = Dot(wo, n);
  switch (m.type) {
    case MaterialType::kDiffuse: {
      if (cos_o == 0) return std::nullopt;
      const Vec3 ns = cos_o > 0 ? n : -n;
      const Vec3 local = SampleCosineHemisphere(u);
      if (local.z <= 0) return std::nullopt;
      BsdfSample s;
      s.wi = Frame(ns).ToWorld(local);
      s.pdf = local.z * kInvPi;
      s.weight = m.reflectance;  // (R/pi) cos / (cos/pi)
      return s;
    }
    case MaterialType::kMirror: {
      BsdfSample s;
      s.wi = Reflect(wo, n);
      s.pdf = 1;
      s.weight = m.reflectance;
      s.specular = true;
      return s;
    }
    case MaterialType::kDielectric: {
      const double fr = FresnelDielectric(cos_o, m.ior);
      BsdfSample s;
      s.specular = true;
      if (u_lobe < fr) {
        s.wi = Reflect(wo, n);
        s.pdf = fr;
        s.weight = RGB(1.0);  // F / F
        return s;
      }
      const bool outside = cos_o > 0;
      const double eta = outside ? m.ior : 1.0 / m.ior;  // eta_t / eta_i
      const auto wt = Refract(wo, outside ? n : -n, eta);
      if (!wt) return std::nullopt;  // unreachable: fr == 1 under total internal reflection
      s.wi = *wt;
      s.pdf = 1.0 - fr;
      s.transmitted = true;
      // Radiance arriving along wi from the eta_t side is compressed into a
      // smaller solid angle on the eta_i side: scale by (eta_i / eta_t)^2.
      s.weight = RGB(mode == TransportMode::kRadiance ? 1.0 / (eta * eta) : 1.0);
      return s;
    }
    case MaterialType::kNull:
      return std::nullopt;
  }
  return std::nullopt;
}

}  // namespace haze
