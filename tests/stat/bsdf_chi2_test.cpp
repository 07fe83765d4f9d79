// Chi-square and consistency tests of the BSDFs in engine/scene/materials.h:
// diffuse sampling against PdfBsdf, smooth-dielectric lobe selection against
// Fresnel, and the geometry and weights of the specular samples.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <iterator>
#include <string>

#include "engine/scene/materials.h"
#include "tests/stat/chi2.h"

namespace haze::stat {
namespace {

// Sphere tests (2 diffuse) + discrete lobe tests (kDielectricCases).
constexpr int kNumTests = 13;

Chi2Options Options(const std::string& name, uint64_t seed) {
  Chi2Options opt;
  opt.name = name;
  opt.seed = seed;
  opt.alpha = SidakAlpha(kNumTests);
  return opt;
}

void ExpectPass(const Chi2Result& r) {
  std::cout << r.report;
  EXPECT_TRUE(r.passed) << r.report;
  EXPECT_EQ(r.invalid, 0u);
}

double DegToRad(double deg) { return deg * kPi / 180.0; }

// A normal off the axes, so that frame construction bugs cannot hide.
const Vec3 kN = Normalize(Vec3(0.2, -0.3, 0.93));

// ---- Diffuse ---------------------------------------------------------------------

Material Diffuse() {
  Material m;
  m.type = MaterialType::kDiffuse;
  m.reflectance = RGB(0.7, 0.5, 0.2);
  return m;
}

const Vec3 kWoAbove = Normalize(Vec3(0.5, 0.4, 0.6));
const Vec3 kWoBelow = Normalize(Vec3(-0.3, 0.6, -0.5));

void TestDiffuseDistribution(const Vec3& wo, const std::string& name, uint64_t seed) {
  const Material m = Diffuse();
  // World-frame cells: the hemisphere boundary cuts through cells, which the
  // adaptive quadrature resolves.
  ExpectPass(SphereChi2Test(
      [&](Rng& rng) -> std::optional<Vec3> {
        const double u_lobe = rng.Uniform();
        const auto s = SampleBsdf(m, wo, kN, u_lobe, NextPoint2(rng), TransportMode::kRadiance);
        if (!s) return std::nullopt;
        return s->wi;
      },
      [&](const Vec3& wi) { return PdfBsdf(m, wo, wi, kN); }, SphereBins{}, Options(name, seed)));
}

TEST(BsdfChi2, DiffuseWoAbove) {
  ASSERT_GT(Dot(kWoAbove, kN), 0);
  TestDiffuseDistribution(kWoAbove, "diffuse, wo above", 601);
}

TEST(BsdfChi2, DiffuseWoBelow) {
  ASSERT_LT(Dot(kWoBelow, kN), 0);
  TestDiffuseDistribution(kWoBelow, "diffuse, wo below", 602);
}

TEST(BsdfChi2, DiffuseSampleWeightsAndPdfs) {
  const Material m = Diffuse();
  for (const Vec3& wo : {kWoAbove, kWoBelow}) {
    for (uint64_t i = 0; i < 100000; ++i) {
      Rng rng(603, 0, i);
      const double u_lobe = rng.Uniform();
      const Point2 u = NextPoint2(rng);
      const auto s = SampleBsdf(m, wo, kN, u_lobe, u, TransportMode::kRadiance);
      ASSERT_TRUE(s.has_value());
      ASSERT_NEAR(Length(s->wi), 1.0, 1e-12);
      ASSERT_GT(Dot(s->wi, kN) * Dot(wo, kN), 0) << "diffuse reflects on the side of wo";
      ASSERT_FALSE(s->specular);
      ASSERT_FALSE(s->transmitted);
      const double pdf = PdfBsdf(m, wo, s->wi, kN);
      ASSERT_NEAR(s->pdf, pdf, 1e-12 * pdf);
      const RGB f = EvalBsdf(m, wo, s->wi, kN);
      const RGB expected = f * (std::abs(Dot(s->wi, kN)) / pdf);
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(s->weight[c], expected[c], 1e-12) << "channel " << c;
      // Reciprocity, and nothing through the surface.
      const RGB f_swapped = EvalBsdf(m, s->wi, wo, kN);
      for (int c = 0; c < 3; ++c) ASSERT_EQ(f_swapped[c], f[c]);
      ASSERT_TRUE(EvalBsdf(m, wo, -s->wi, kN).IsBlack());
      ASSERT_EQ(PdfBsdf(m, wo, -s->wi, kN), 0.0);
    }
  }
}

// ---- Smooth dielectric -----------------------------------------------------------

struct DielectricCase {
  double ior;        // eta_inside / eta_outside
  bool from_inside;  // wo on the side opposite to the normal
  double theta_deg;  // angle of wo to the normal on its side
};

std::string Name(const DielectricCase& c) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "dielectric ior %.4g, wo %s at %.4g deg", c.ior,
                c.from_inside ? "inside" : "outside", c.theta_deg);
  return buf;
}

constexpr double kBrewster15 = 56.309932474020215;  // atan(1.5) in degrees
// Critical angles: 41.81 deg inside ior 1.5; 48.75 deg outside ior 1/1.33.
const DielectricCase kDielectricCases[] = {
    {1.5, false, 0.0},         {1.5, false, 30.0},        {1.5, false, kBrewster15}, {1.5, false, 80.0},
    {1.5, true, 20.0},         {1.5, true, 41.0},         {1.5, true, 60.0},  // total internal reflection
    {1.0 / 1.33, false, 30.0}, {1.0 / 1.33, false, 60.0},                     // total internal reflection
    {1.0 / 1.33, true, 30.0},  {1.0 / 1.33, true, 80.0},
};
static_assert(std::size(kDielectricCases) + 2 == kNumTests);

// Worst deviations seen over all samples of one case.
struct SpecularErrors {
  double reflect = 0, snell = 0, coplanar = 0, weight = 0, pdf = 0;
  uint64_t wrong_side = 0, wrong_flags = 0, mode_mismatch = 0, forward = 0;
};

class DielectricChi2 : public testing::TestWithParam<int> {};

TEST_P(DielectricChi2, LobesGeometryAndWeights) {
  const DielectricCase& c = kDielectricCases[GetParam()];
  SCOPED_TRACE(Name(c));
  Material m;
  m.type = MaterialType::kDielectric;
  m.ior = c.ior;
  const Vec3 side = c.from_inside ? -kN : kN;
  const Vec3 tangent = Frame(kN).s;
  const double th = DegToRad(c.theta_deg);
  const Vec3 wo = Normalize(side * std::cos(th) + tangent * std::sin(th));
  const double fr = FresnelDielectric(Dot(wo, kN), c.ior);
  // eta_i: index on the side of wo; eta = eta_t / eta_i.
  const double eta_i = c.from_inside ? c.ior : 1.0, eta_t = c.from_inside ? 1.0 : c.ior;
  const double eta = eta_t / eta_i;
  const Vec3 plane_normal = Cross(wo, kN);
  const double sin_i = Length(plane_normal);

  SpecularErrors err;
  const auto sample = [&](Rng& rng) -> int {
    const double u_lobe = rng.Uniform();
    const Point2 u = NextPoint2(rng);
    const auto s = SampleBsdf(m, wo, kN, u_lobe, u, TransportMode::kRadiance);
    const auto si = SampleBsdf(m, wo, kN, u_lobe, u, TransportMode::kImportance);
    if (!s || !si) return -1;
    if (!(si->wi == s->wi) || si->transmitted != s->transmitted) ++err.mode_mismatch;
    if (!s->specular) ++err.wrong_flags;
    const Vec3& wi = s->wi;
    if (!s->transmitted) {
      if (Dot(wi, kN) * Dot(wo, kN) <= 0) ++err.wrong_side;
      err.reflect = std::max(err.reflect, Length(wi - Reflect(wo, kN)));
      err.pdf = std::max(err.pdf, std::abs(s->pdf - fr));
      for (int k = 0; k < 3; ++k) {
        err.weight = std::max({err.weight, std::abs(s->weight[k] - 1.0), std::abs(si->weight[k] - 1.0)});
      }
      return 0;
    }
    if (Dot(wi, kN) * Dot(wo, kN) >= 0) ++err.wrong_side;
    err.snell = std::max(err.snell, std::abs(eta_i * sin_i - eta_t * Length(Cross(wi, kN))));
    if (sin_i > 1e-9) {
      err.coplanar = std::max(err.coplanar, std::abs(Dot(wi, plane_normal)) / sin_i);
      // The ray goes on: tangential parts of wo and wi point opposite ways.
      if (Dot(wi - kN * Dot(wi, kN), wo - kN * Dot(wo, kN)) > 0) ++err.forward;
    }
    err.pdf = std::max(err.pdf, std::abs(s->pdf - (1.0 - fr)));
    for (int k = 0; k < 3; ++k) {
      err.weight =
          std::max({err.weight, std::abs(s->weight[k] - 1.0 / (eta * eta)), std::abs(si->weight[k] - 1.0)});
    }
    return 1;
  };
  ExpectPass(DiscreteChi2Test(sample, {fr, 1.0 - fr}, Options(Name(c), 700 + uint64_t(GetParam()))));
  EXPECT_LE(err.reflect, 1e-15);
  EXPECT_LE(err.snell, 1e-12) << "eta_i sin_i != eta_t sin_t";
  EXPECT_LE(err.coplanar, 1e-12) << "refracted ray leaves the plane of incidence";
  EXPECT_LE(err.weight, 1e-12) << "expected 1 (reflection), 1/eta^2 = " << 1.0 / (eta * eta)
                               << " (refraction, radiance), 1 (refraction, importance)";
  EXPECT_LE(err.pdf, 1e-15);
  EXPECT_EQ(err.wrong_side, 0u);
  EXPECT_EQ(err.wrong_flags, 0u);
  EXPECT_EQ(err.mode_mismatch, 0u);
  EXPECT_EQ(err.forward, 0u);
}

INSTANTIATE_TEST_SUITE_P(Cases, DielectricChi2, testing::Range(0, int(std::size(kDielectricCases))));

TEST(BsdfChi2, DielectricTotalInternalReflectionCasesAreTir) {
  // Guards the case list: the chi-square above only sees TIR through fr == 1.
  EXPECT_EQ(FresnelDielectric(-std::cos(DegToRad(60.0)), 1.5), 1.0);
  EXPECT_EQ(FresnelDielectric(std::cos(DegToRad(60.0)), 1.0 / 1.33), 1.0);
  EXPECT_LT(FresnelDielectric(-std::cos(DegToRad(41.0)), 1.5), 1.0);
}

// ---- Fresnel ---------------------------------------------------------------------

// Reflectance and transmittance from the amplitude coefficients (Hecht,
// Optics, 4.4), written independently of FresnelDielectric. n1 on the side of
// the incident light.
struct FresnelRT {
  double r, t;
};
FresnelRT FresnelFromAmplitudes(double cos_i, double n1, double n2) {
  const double sin_t = n1 / n2 * std::sqrt(1.0 - cos_i * cos_i);
  if (sin_t >= 1.0) return {1.0, 0.0};
  const double cos_t = std::sqrt(1.0 - sin_t * sin_t);
  const double rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
  const double ts = 2.0 * n1 * cos_i / (n1 * cos_i + n2 * cos_t);
  const double rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
  const double tp = 2.0 * n1 * cos_i / (n2 * cos_i + n1 * cos_t);
  const double beam = (n2 * cos_t) / (n1 * cos_i);  // ratio of beam cross-sections and speeds
  return {0.5 * (rs * rs + rp * rp), 0.5 * beam * (ts * ts + tp * tp)};
}

TEST(Fresnel, NormalIncidence) {
  for (double eta : {1.5, 1.33, 1.0 / 1.33, 2.4}) {
    const double r0 = Sqr((eta - 1.0) / (eta + 1.0));
    EXPECT_NEAR(FresnelDielectric(1.0, eta), r0, 1e-15) << eta;
    EXPECT_NEAR(FresnelDielectric(-1.0, eta), r0, 1e-15) << eta;
  }
  EXPECT_NEAR(FresnelDielectric(1.0, 1.5), 0.04, 1e-15);
}

TEST(Fresnel, BrewsterAngle) {
  // At Brewster's angle the p-polarised part is not reflected, so the
  // unpolarised value is half of r_perp^2, and theta_i + theta_t = 90 deg
  // gives r_perp = (1 - eta^2) / (1 + eta^2).
  for (double eta : {1.5, 1.33, 1.0 / 1.33}) {
    const double expected = 0.5 * Sqr((eta * eta - 1.0) / (eta * eta + 1.0));
    const double th = std::atan(eta);
    const double th_t = std::asin(std::sin(th) / eta);
    EXPECT_NEAR(th + th_t, 0.5 * kPi, 1e-14);
    const double rs = std::sin(th - th_t) / std::sin(th + th_t);  // Fresnel's sine law
    EXPECT_NEAR(0.5 * rs * rs, expected, 1e-15);
    EXPECT_NEAR(FresnelDielectric(std::cos(th), eta), expected, 1e-15) << eta;
    // From inside, Brewster's angle is atan(1 / eta), with the same reflectance.
    EXPECT_NEAR(FresnelDielectric(-std::cos(std::atan(1.0 / eta)), eta), expected, 1e-15) << eta;
  }
  EXPECT_NEAR(FresnelDielectric(std::cos(DegToRad(kBrewster15)), 1.5), 0.5 * Sqr(1.25 / 3.25), 1e-15);
}

TEST(Fresnel, TotalInternalReflection) {
  const double critical = std::asin(1.0 / 1.5);
  EXPECT_EQ(FresnelDielectric(-std::cos(critical + 1e-6), 1.5), 1.0);
  EXPECT_EQ(FresnelDielectric(-std::cos(DegToRad(70.0)), 1.5), 1.0);
  EXPECT_EQ(FresnelDielectric(-1e-9, 1.5), 1.0);
  EXPECT_LT(FresnelDielectric(-std::cos(critical - 1e-3), 1.5), 1.0);
  // Outside a less dense inclusion (ior < 1) the outside is the dense side.
  EXPECT_EQ(FresnelDielectric(std::cos(std::asin(1.0 / 1.33) + 1e-6), 1.0 / 1.33), 1.0);
  EXPECT_FALSE(Refract(Normalize(Vec3(0.9, 0, 0.3)), Vec3(0, 0, 1), 1.0 / 1.5).has_value());
}

TEST(Fresnel, EnergyReciprocityAndGrazing) {
  for (double ior : {1.5, 1.0 / 1.33}) {
    for (bool inside : {false, true}) {
      const double n1 = inside ? ior : 1.0, n2 = inside ? 1.0 : ior;
      for (double deg = 0; deg < 90.0; deg += 0.5) {
        const double cos_i = std::cos(DegToRad(deg));
        const FresnelRT rt = FresnelFromAmplitudes(cos_i, n1, n2);
        const double f = FresnelDielectric(inside ? -cos_i : cos_i, ior);
        EXPECT_NEAR(f, rt.r, 1e-12) << ior << " " << inside << " " << deg;
        EXPECT_NEAR(rt.r + rt.t, 1.0, 1e-12) << ior << " " << inside << " " << deg;
        // Reciprocity: the same reflectance seen from the refracted direction.
        const double sin_t = n1 / n2 * std::sin(DegToRad(deg));
        if (sin_t < 1.0) {
          const double cos_t = std::sqrt(1.0 - sin_t * sin_t);
          EXPECT_NEAR(FresnelDielectric(inside ? cos_t : -cos_t, ior), f, 1e-12) << deg;
        }
      }
    }
  }
  EXPECT_NEAR(FresnelDielectric(1e-9, 1.5), 1.0, 1e-8);
  EXPECT_EQ(FresnelDielectric(0.0, 1.5), 1.0);
}

}  // namespace
}  // namespace haze::stat
