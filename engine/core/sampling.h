// Warps from [0,1)^2 to common distributions, with their densities.
// Every sampler here has a chi-square test in tests/stat/.
#pragma once

#include "engine/core/frame.h"
#include "engine/core/math.h"

namespace haze {

/// Concentric disk map (Shirley & Chiu 1997), unit disk.
inline Point2 SampleConcentricDisk(Point2 u) {
  const double ox = 2.0 * u.x - 1.0, oy = 2.0 * u.y - 1.0;
  if (ox == 0 && oy == 0) return {0, 0};
  double r, theta;
  if (std::abs(ox) > std::abs(oy)) {
    r = ox;
    theta = (kPi / 4.0) * (oy / ox);
  } else {
    r = oy;
    theta = kPi / 2.0 - (kPi / 4.0) * (ox / oy);
  }
  return {r * std::cos(theta), r * std::sin(theta)};
}

inline Vec3 SampleUniformSphere(Point2 u) {
  const double z = 1.0 - 2.0 * u.x;
  const double r = SafeSqrt(1.0 - z * z);
  const double phi = 2.0 * kPi * u.y;
  return {r * std::cos(phi), r * std::sin(phi), z};
}
inline constexpr double UniformSpherePdf() { return kInv4Pi; }

/// Cosine-weighted hemisphere around +z (Malley's method).
inline Vec3 SampleCosineHemisphere(Point2 u) {
  const Point2 d = SampleConcentricDisk(u);
  return {d.x, d.y, SafeSqrt(1.0 - d.x * d.x - d.y * d.y)};
}
inline double CosineHemispherePdf(double cos_theta) { return cos_theta > 0 ? cos_theta * kInvPi : 0.0; }

/// Uniform over the cone of directions within acos(cos_max) of +z.
inline Vec3 SampleUniformCone(Point2 u, double cos_max) {
  const double cos_theta = 1.0 - u.x * (1.0 - cos_max);
  const double sin_theta = SafeSqrt(1.0 - cos_theta * cos_theta);
  const double phi = 2.0 * kPi * u.y;
  return {sin_theta * std::cos(phi), sin_theta * std::sin(phi), cos_theta};
}
inline double UniformConePdf(double cos_max) { return 1.0 / (2.0 * kPi * (1.0 - cos_max)); }

/// Barycentrics (b0, b1) of a uniform point on a triangle (Heitz 2019 low-distortion map).
inline Point2 SampleUniformTriangle(Point2 u) {
  double b0, b1;
  if (u.x < u.y) {
    b0 = u.x / 2.0;
    b1 = u.y - b0;
  } else {
    b1 = u.y / 2.0;
    b0 = u.x - b1;
  }
  return {b0, b1};
}

/// Henyey-Greenstein phase function of the cosine between the propagation
/// directions before and after scattering (PHYSICS.md; g > 0 forward).
inline double HenyeyGreenstein(double cos_theta, double g) {
  const double denom = 1.0 + g * g - 2.0 * g * cos_theta;
  return kInv4Pi * (1.0 - g * g) / (denom * std::sqrt(denom));
}

/// Cosine of the deflection angle drawn from HG by inverting its CDF.
inline double SampleHenyeyGreensteinCos(double u, double g) {
  if (std::abs(g) < 1e-3) return 1.0 - 2.0 * u;
  const double s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
  return Clamp((1.0 + g * g - s * s) / (2.0 * g), -1.0, 1.0);
}

/// New propagation direction after scattering a photon travelling along
/// `dir`; the density is HenyeyGreenstein(Dot(dir, result), g).
inline Vec3 SampleHenyeyGreenstein(const Vec3& dir, double g, Point2 u) {
  const double cos_theta = SampleHenyeyGreensteinCos(u.x, g);
  const double sin_theta = SafeSqrt(1.0 - cos_theta * cos_theta);
  const double phi = 2.0 * kPi * u.y;
  return Frame(dir).ToWorld({sin_theta * std::cos(phi), sin_theta * std::sin(phi), cos_theta});
}

/// Power heuristic (beta = 2) for two strategies given their pdfs in the same measure.
inline double PowerHeuristic(double pdf_a, double pdf_b) {
  if (std::isinf(pdf_a)) return 1.0;
  const double a = pdf_a * pdf_a, b = pdf_b * pdf_b;
  return a + b > 0 ? a / (a + b) : 0.0;
}

}  // namespace haze
