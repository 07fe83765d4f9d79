// Chi-square tests of the warps in engine/core/sampling.h, and self-tests of
// the chi-square framework (tests/stat/chi2.h): the special functions, the
// pooling, and that a deliberately wrong pdf is rejected.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "engine/core/sampling.h"
#include "tests/stat/chi2.h"

namespace haze::stat {
namespace {

// Number of sampler tests in this file that must pass, for the Sidak correction
// (the framework self-tests below compare against fixed thresholds instead).
constexpr int kNumTests = 16;

Chi2Options Options(const std::string& name, uint64_t seed) {
  Chi2Options opt;
  opt.name = name;
  opt.seed = seed;
  opt.alpha = SidakAlpha(kNumTests);
  return opt;
}

std::string Str(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

void ExpectPass(const Chi2Result& r) {
  std::cout << r.report;
  EXPECT_TRUE(r.passed) << r.report;
  EXPECT_EQ(r.invalid, 0u);
}

const Vec3 kDir = Normalize(Vec3(0.3, -0.5, 0.8));  // no symmetry with the axes

// cos edges from -1 to 1 whose distance to the pole (1 - cos) shrinks
// geometrically from 2 to t_min: resolves a peak of width ~t_min at cos = 1.
std::vector<double> PeakEdges(int n, double t_min) {
  std::vector<double> edges;
  for (int k = 0; k < n; ++k) edges.push_back(1.0 - 2.0 * std::pow(t_min / 2.0, double(k) / (n - 1)));
  edges.front() = -1.0;
  edges.push_back(1.0);
  return edges;
}

// ---- Sphere and hemisphere warps ---------------------------------------------

TEST(WarpsChi2, UniformSphere) {
  ExpectPass(SphereChi2Test([](Rng& rng) { return std::optional(SampleUniformSphere(NextPoint2(rng))); },
                            [](const Vec3&) { return UniformSpherePdf(); }, SphereBins{},
                            Options("UniformSphere", 101)));
}

TEST(WarpsChi2, CosineHemisphere) {
  // 10 equal cos bins put an edge at cos = 0, where the pdf jumps to zero.
  ExpectPass(SphereChi2Test([](Rng& rng) { return std::optional(SampleCosineHemisphere(NextPoint2(rng))); },
                            [](const Vec3& w) { return CosineHemispherePdf(w.z); }, SphereBins{},
                            Options("CosineHemisphere", 102)));
}

void TestCone(double cos_max, double guard, uint64_t seed) {
  // Ten cos bins inside the cone; the band [guard, cos_max] just outside it
  // and the rest of the sphere expect nothing, so any spill fails outright.
  SphereBins bins;
  bins.cos_edges = {-1.0, guard};
  for (double c : UniformEdges(cos_max, 1.0, 10)) bins.cos_edges.push_back(c);
  const double pdf_in = UniformConePdf(cos_max);
  ExpectPass(
      SphereChi2Test([=](Rng& rng) { return std::optional(SampleUniformCone(NextPoint2(rng), cos_max)); },
                     [=](const Vec3& w) { return w.z >= cos_max ? pdf_in : 0.0; }, bins,
                     Options("UniformCone(" + Str(cos_max) + ")", seed)));
}

TEST(WarpsChi2, UniformConeWide) { TestCone(0.3, 0.2, 103); }
TEST(WarpsChi2, UniformConeNarrow) { TestCone(0.95, 0.9, 104); }

// ---- Henyey-Greenstein ---------------------------------------------------------

class HenyeyGreensteinChi2 : public testing::TestWithParam<double> {};

TEST_P(HenyeyGreensteinChi2, WorldFrame) {
  const double g = GetParam();
  ExpectPass(SphereChi2Test(
      [=](Rng& rng) { return std::optional(SampleHenyeyGreenstein(kDir, g, NextPoint2(rng))); },
      [=](const Vec3& w) { return HenyeyGreenstein(Dot(kDir, w), g); }, SphereBins{},
      Options("HG world g=" + Str(g), 200 + uint64_t(std::lround(10 * (g + 1))))));
}

INSTANTIATE_TEST_SUITE_P(G, HenyeyGreensteinChi2, testing::Values(-0.9, -0.3, 0.0, 0.5, 0.9),
                         [](const testing::TestParamInfo<double>& param) {
                           // Test names may not hold '-' or '.': encode 10 (g + 1).
                           std::string name = "g";
                           name += std::to_string(int(std::lround(param.param * 10 + 10)));
                           return name;
                         });

void TestPeakedHg(double g, uint64_t seed) {
  // For |g| = 0.9 the lobe has width 1 - cos ~ (1 - |g|)^2 / (2|g|) ~ 0.0056,
  // so in the world frame 88% of the mass lands in two or three of the 200
  // cells and a wrong peak shape would go unseen. Binning around the lobe
  // axis with cos edges refining geometrically toward it down to 2e-4 puts
  // ~6 bands across the peak and >= 700 expected samples in every cell; the
  // phi slices then test the rotation about the axis (Frame(dir)).
  SphereBins bins;
  bins.frame = Frame(g > 0 ? kDir : -kDir);
  bins.cos_edges = PeakEdges(16, 2e-4);
  ExpectPass(SphereChi2Test(
      [=](Rng& rng) { return std::optional(SampleHenyeyGreenstein(kDir, g, NextPoint2(rng))); },
      [=](const Vec3& w) { return HenyeyGreenstein(Dot(kDir, w), g); }, bins,
      Options("HG lobe frame g=" + Str(g), seed)));
}

TEST(WarpsChi2, HenyeyGreensteinPeakForward) { TestPeakedHg(0.9, 301); }
TEST(WarpsChi2, HenyeyGreensteinPeakBackward) { TestPeakedHg(-0.9, 302); }

void TestHgCos(double g, uint64_t seed) {
  // The scalar inversion alone, over [-1, 1]: the density of cos theta is 2 pi HG.
  ExpectPass(
      IntervalChi2Test([=](Rng& rng) { return std::optional(SampleHenyeyGreensteinCos(rng.Uniform(), g)); },
                       [=](double c) { return 2.0 * kPi * HenyeyGreenstein(c, g); }, UniformEdges(-1, 1, 50),
                       Options("HG cos g=" + Str(g), seed)));
}

TEST(WarpsChi2, HenyeyGreensteinCos) {
  TestHgCos(0.5, 401);
  TestHgCos(-0.7, 402);
  TestHgCos(9e-4, 403);  // the isotropic shortcut below |g| = 1e-3 is statistically invisible
}

// ---- Planar warps --------------------------------------------------------------

TEST(WarpsChi2, UniformTriangle) {
  ExpectPass(
      BarycentricChi2Test([](Rng& rng) { return std::optional(SampleUniformTriangle(NextPoint2(rng))); }, 20,
                          Options("UniformTriangle", 501)));
}

TEST(WarpsChi2, ConcentricDisk) {
  // A Cartesian grid (not polar cells) so that each octant of the square to
  // disk map is checked; cells cut by the rim get their exact share.
  ExpectPass(Grid2DChi2Test([](Rng& rng) { return std::optional(SampleConcentricDisk(NextPoint2(rng))); },
                            [](Point2 p) { return p.x * p.x + p.y * p.y <= 1.0 ? kInvPi : 0.0; }, {-1, -1},
                            {1, 1}, 20, 20, Options("ConcentricDisk", 502)));
}

// ---- Framework self-tests ------------------------------------------------------

TEST(Chi2Framework, IncompleteGammaClosedForms) {
  for (double x : {1e-3, 0.1, 1.0, 2.0, 5.0, 30.0}) {
    EXPECT_NEAR(RegularizedGammaQ(1.0, x) / std::exp(-x), 1.0, 1e-12) << x;
    EXPECT_NEAR(RegularizedGammaQ(0.5, x) / std::erfc(std::sqrt(x)), 1.0, 1e-10) << x;
  }
  // Integer a: Q(n, x) = e^-x sum_{k<n} x^k / k!, on both sides of the
  // series / continued-fraction switch at x = a + 1.
  for (int n : {1, 3, 10, 50}) {
    for (double x : {0.5, n - 1.0, n + 1.0, n + 1.5, 2.0 * n, 3.0 * n}) {
      double term = std::exp(-x), sum = 0;
      for (int k = 0; k < n; ++k) {
        sum += term;
        term *= x / (k + 1);
      }
      EXPECT_NEAR(RegularizedGammaQ(n, x), sum, 1e-12 * std::max(1.0, sum)) << n << " " << x;
      EXPECT_NEAR(RegularizedGammaP(n, x) + RegularizedGammaQ(n, x), 1.0, 1e-13);
    }
  }
  EXPECT_EQ(RegularizedGammaQ(2.0, 0.0), 1.0);
  EXPECT_TRUE(std::isnan(RegularizedGammaQ(-1.0, 1.0)));
}

TEST(Chi2Framework, Chi2SurvivalTableValues) {
  // Critical values from standard chi-square tables.
  EXPECT_NEAR(Chi2Survival(3.841459, 1), 0.05, 1e-6);
  EXPECT_NEAR(Chi2Survival(23.209251, 10), 0.01, 1e-6);
  EXPECT_NEAR(Chi2Survival(135.806723, 100), 0.01, 1e-6);
  EXPECT_NEAR(Chi2Survival(249.445127, 200), 0.01, 1e-6);
  // Far tail keeps relative precision (continued fraction, not 1 - P).
  EXPECT_NEAR(Chi2Survival(200.0, 2) / std::exp(-100.0), 1.0, 1e-12);
  EXPECT_EQ(Chi2Survival(0.0, 5), 1.0);
}

TEST(Chi2Framework, Sidak) {
  EXPECT_NEAR(SidakAlpha(1), 0.01, 1e-15);
  const double a = SidakAlpha(16);
  EXPECT_NEAR(std::pow(1.0 - a, 16), 0.99, 1e-14);
  EXPECT_LT(a, 0.01 / 16 * 1.01);
}

TEST(Chi2Framework, AdaptiveSimpson) {
  EXPECT_NEAR(AdaptiveSimpson([](double x) { return std::exp(x); }, 0, 1, 1e-12), std::exp(1.0) - 1, 1e-11);
  EXPECT_NEAR(AdaptiveSimpson([](double x) { return std::sqrt(x); }, 0, 1, 1e-10), 2.0 / 3.0, 1e-8);
  EXPECT_NEAR(AdaptiveSimpson([](double x) { return x < 0.3 ? 1.0 : 0.0; }, 0, 1, 1e-10), 0.3, 1e-8);
}

TEST(Chi2Framework, PoolsSmallCells) {
  // Three outcomes expecting one sample each are pooled together with the
  // smallest large cell (the pool must itself reach 5): 2 cells, dof 1.
  const std::vector<double> p = {0.5, 0.5 - 3e-6, 1e-6, 1e-6, 1e-6};
  Chi2Options opt = Options("pooling", 7);
  const Chi2Result r = DiscreteChi2Test(
      [&](Rng& rng) {
        double u = rng.Uniform();
        for (int k = 0; k < 5; ++k) {
          if (u < p[size_t(k)]) return k;
          u -= p[size_t(k)];
        }
        return 4;
      },
      p, opt);
  std::cout << r.report;
  EXPECT_EQ(r.dof, 1);
  EXPECT_TRUE(r.passed) << r.report;
}

TEST(Chi2Framework, RejectsSamplesWherePdfIsZero) {
  const Chi2Result r =
      DiscreteChi2Test([](Rng& rng) { return rng.Uniform() < 1e-4 ? 2 : int(rng.UniformInt(2)); },
                       {0.5, 0.5, 0.0}, Options("impossible outcome", 8));
  EXPECT_FALSE(r.passed);
  EXPECT_EQ(r.p_value, 0.0);
  EXPECT_NE(r.report.find("expected count 0"), std::string::npos) << r.report;
}

TEST(Chi2Framework, RejectsWrongHenyeyGreensteinPdf) {
  // Proof that the sphere test has teeth: sampled with g = 0.5, claimed 0.4.
  const Chi2Result r = SphereChi2Test(
      [](Rng& rng) { return std::optional(SampleHenyeyGreenstein(kDir, 0.5, NextPoint2(rng))); },
      [](const Vec3& w) { return HenyeyGreenstein(Dot(kDir, w), 0.4); }, SphereBins{},
      Options("deliberately wrong HG", 9));
  std::cout << r.report;
  EXPECT_FALSE(r.passed);
  EXPECT_LT(r.p_value, 1e-6);
  EXPECT_NEAR(r.pdf_integral, 1.0, 1e-6);  // both are normalised: only the shape differs
  EXPECT_NE(r.report.find("worst cells"), std::string::npos);
}

TEST(Chi2Framework, RejectsUnnormalisedPdf) {
  // Right shape, 1% too much mass: the integral check must catch it.
  const Chi2Result r = SphereChi2Test(
      [](Rng& rng) { return std::optional(SampleUniformSphere(NextPoint2(rng))); },
      [](const Vec3&) { return 1.01 * kInv4Pi; }, SphereBins{}, Options("unnormalised pdf", 10));
  EXPECT_FALSE(r.passed);
  EXPECT_NEAR(r.pdf_integral, 1.01, 1e-6);
  EXPECT_NE(r.report.find("pdf integrates"), std::string::npos) << r.report;
}

TEST(Chi2Framework, RejectsNonFinitePdf) {
  // A pdf producing NaN must fail the test, not stall the quadrature.
  const Chi2Result r = IntervalChi2Test([](Rng& rng) { return std::optional(rng.Uniform()); },
                                        [](double x) { return x < 0.5 ? 1.0 : std::sqrt(0.5 - x); },
                                        UniformEdges(0, 1, 10), Options("NaN pdf", 13));
  EXPECT_FALSE(r.passed);
  EXPECT_NE(r.report.find("non-finite"), std::string::npos) << r.report;
}

TEST(Chi2Framework, RejectsWrongIntervalPdf) {
  // u^0.98 instead of u: a 2% distortion.
  const Chi2Result r =
      IntervalChi2Test([](Rng& rng) { return std::optional(std::pow(rng.Uniform(), 0.98)); },
                       [](double) { return 1.0; }, UniformEdges(0, 1, 40), Options("wrong interval pdf", 11));
  EXPECT_FALSE(r.passed);
  EXPECT_LT(r.p_value, 1e-6);
}

TEST(Chi2Framework, RejectsNonUniformTriangle) {
  // The classic mistake: b0 = u, b1 = v (1 - b0) without the square root.
  const Chi2Result r = BarycentricChi2Test(
      [](Rng& rng) {
        const double u = rng.Uniform(), v = rng.Uniform() * (1.0 - u);
        return std::optional(Point2{u, v});
      },
      20, Options("non-uniform triangle", 12));
  EXPECT_FALSE(r.passed);
  EXPECT_LT(r.p_value, 1e-6);
}

}  // namespace
}  // namespace haze::stat
