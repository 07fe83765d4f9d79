// Chi-square tests of the VRL line samplers (integrators/vrl/vrl_sampling.h):
// the sinh-warped VRL point, equiangular sampling (plain, and weighted by
// the product of two phase functions) and truncated exponential distances, in generic, near-parallel and
// intersecting configurations, with pdf normalisation by quadrature; and the joint estimator of the double
// line integral of 1/d^2 against quadrature, with bounded weights.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "engine/core/sampling.h"
#include "integrators/vrl/vrl_sampling.h"
#include "tests/stat/chi2.h"

namespace haze::stat {
namespace {

constexpr int kNumTests = 13;

Chi2Options Options(const std::string& name, uint64_t seed) {
  Chi2Options opt;
  opt.name = name;
  opt.seed = seed;
  opt.samples = 400'000;
  opt.alpha = SidakAlpha(kNumTests);
  return opt;
}

void ExpectPass(const Chi2Result& r) {
  std::cout << r.report;
  EXPECT_TRUE(r.passed) << r.report;
  EXPECT_EQ(r.invalid, 0u);
}

// Edges over [lo, hi] refining geometrically toward x0 on both sides (down
// to `finest`), so a peak at x0 is resolved; x0 may lie outside [lo, hi].
std::vector<double> PeakEdgesAround(double lo, double hi, double x0, double finest, int per_side) {
  std::vector<double> e{lo};
  auto side = [&](double from, double to) {  // from x0 outwards to `to`
    const double span = std::abs(to - from);
    if (span <= 0) return std::vector<double>{};
    std::vector<double> s;
    for (int k = 0; k < per_side; ++k)
      s.push_back(from +
                  std::copysign(span * std::pow(finest / span, 1.0 - double(k) / per_side), to - from));
    return s;
  };
  if (x0 > lo && x0 < hi) {
    auto left = side(x0, lo);
    for (auto it = left.rbegin(); it != left.rend(); ++it) e.push_back(*it);
    e.push_back(x0);
    for (double x : side(x0, hi)) e.push_back(x);
  } else {
    for (double x : UniformEdges(lo, hi, 2 * per_side)) e.push_back(x);
    e.erase(e.begin());
  }
  if (e.back() != hi) e.push_back(hi);
  std::vector<double> clean{e[0]};
  for (size_t i = 1; i < e.size(); ++i)
    if (e[i] > clean.back()) clean.push_back(e[i]);
  return clean;
}

struct Lines {
  Vec3 o, d;  // camera line
  Vec3 p, w;  // VRL
  double length;
};

// Skew lines, closest approach inside the VRL.
const Lines kSkew{{0, 0, 0}, Normalize(Vec3(1, 0.2, 0)), {0.5, -1, 0.3}, Normalize(Vec3(-0.3, 1, 0.4)), 2.5};
// Nearly parallel (1e-4 rad): the warp is almost flat but not the fallback.
const Lines kNearParallel{{0, 0, 0}, {1, 0, 0}, {-1, 0.2, 0}, Normalize(Vec3(1, 1e-4, 0)), 3};
// Parallel to 1e-8 rad: the uniform fallback.
const Lines kParallel{{0, 0, 0}, {1, 0, 0}, {-1, 0.2, 0}, Normalize(Vec3(1, 1e-8, 0)), 3};
// The VRL crosses the camera line at v = 0.7: h0 = 0, the floor h_min rules.
const Lines kIntersecting{{0, 0, 0},
                          {1, 0, 0},
                          Vec3(0.4, 0, 0) - Normalize(Vec3(0.6, 0.8, 0)) * 0.7,
                          Normalize(Vec3(0.6, 0.8, 0)),
                          2};

void TestVrlPoint(const Lines& l, const std::string& name, uint64_t seed) {
  const VrlPointSampler s(l.o, l.d, l.p, l.w, l.length);
  const double v0 = s.closest();
  auto opt = Options("VrlPoint " + name, seed);
  opt.quadrature_eps = 1e-10;
  ExpectPass(IntervalChi2Test([&](Rng& rng) { return std::optional(s.Sample(rng.Uniform())); },
                              [&](double v) { return s.Pdf(v); }, PeakEdgesAround(0, l.length, v0, 1e-4, 20),
                              opt));
}

TEST(VrlSamplingChi2, VrlPointSkew) { TestVrlPoint(kSkew, "skew", 11); }
TEST(VrlSamplingChi2, VrlPointNearParallel) { TestVrlPoint(kNearParallel, "near parallel", 12); }
TEST(VrlSamplingChi2, VrlPointParallel) {
  EXPECT_TRUE(
      VrlPointSampler(kParallel.o, kParallel.d, kParallel.p, kParallel.w, kParallel.length).uniform());
  TestVrlPoint(kParallel, "parallel", 13);
}
TEST(VrlSamplingChi2, VrlPointIntersecting) {
  const VrlPointSampler s(kIntersecting.o, kIntersecting.d, kIntersecting.p, kIntersecting.w,
                          kIntersecting.length);
  EXPECT_NEAR(s.closest(), 0.7, 1e-12);
  // The pdf peaks at 1 / (range h_min) there: large but finite.
  EXPECT_TRUE(std::isfinite(s.Pdf(0.7)));
  TestVrlPoint(kIntersecting, "intersecting", 14);
}

void TestEquiangular(const Vec3& c, double t0, double t1, const std::string& name, uint64_t seed,
                     double finest = 1e-4) {
  const Vec3 o{0.1, -0.2, 0.3}, d = Normalize(Vec3(0.3, 0.4, -1));
  const EquiangularSampler s(o, d, t0, t1, c);
  ASSERT_TRUE(s.valid());
  auto opt = Options("Equiangular " + name, seed);
  opt.quadrature_eps = 1e-10;
  ExpectPass(IntervalChi2Test([&](Rng& rng) { return std::optional(s.Sample(rng.Uniform())); },
                              [&](double t) { return s.Pdf(t); },
                              PeakEdgesAround(t0, t1, s.foot(), finest, 20), opt));
}

TEST(VrlSamplingChi2, EquiangularOffLine) { TestEquiangular({1, 0.5, -0.5}, 0, 3, "off line", 21); }
TEST(VrlSamplingChi2, EquiangularFootOutside) { TestEquiangular({-1, 0.5, 2}, 0.5, 4, "foot outside", 22); }
TEST(VrlSamplingChi2, EquiangularOnLine) {
  // The centre on the line (h = 0): the floor (~1e-9) keeps the pdf finite;
  // cells down to 1e-11 resolve the resulting spike.
  const Vec3 o{0.1, -0.2, 0.3}, d = Normalize(Vec3(0.3, 0.4, -1));
  TestEquiangular(o + d * 1.2, 0, 3, "on line", 23, 1e-11);
}
TEST(VrlSamplingChi2, EquiangularLongRange) {
  // A segment much longer than the distance (stands in for an infinite one).
  TestEquiangular({0.5, 0, 0}, 0, 1e4, "long", 24);
}

// Equiangular sampling weighted by HG(a cos + b sin, g_l) HG(-sin, g_c), as
// vrl's gather in anisotropic media uses it.
void TestWeightedEquiangular(const Vec3& c, double t1, double g_l, double g_c, const std::string& name,
                             uint64_t seed) {
  const Vec3 o{0.1, -0.2, 0.3}, d = Normalize(Vec3(0.3, 0.4, -1));
  const EquiangularSampler base(o, d, 0, t1, c);
  ASSERT_TRUE(base.valid());
  const Vec3 n = Normalize(o + d * base.foot() - c), vrl_dir = Normalize(Vec3(0.2, -1, 0.5));
  const double a = Dot(vrl_dir, n), b = Dot(vrl_dir, d);
  const WeightedEquiangularSampler s(base, [&](double sin_t, double cos_t) {
    return HenyeyGreenstein(a * cos_t + b * sin_t, g_l) * HenyeyGreenstein(-sin_t, g_c);
  });
  auto opt = Options("Weighted equiangular " + name, seed);
  opt.quadrature_eps = 1e-10;
  ExpectPass(IntervalChi2Test([&](Rng& rng) { return std::optional(s.Sample(rng.Uniform())); },
                              [&](double t) { return s.Pdf(t); },
                              PeakEdgesAround(0, t1, base.foot(), 1e-4, 20), opt));
}

TEST(VrlSamplingChi2, WeightedEquiangularForward) {
  TestWeightedEquiangular({1, 0.5, -0.5}, 3, 0.8, 0.7, "forward", 25);
}
TEST(VrlSamplingChi2, WeightedEquiangularLongBackward) {
  TestWeightedEquiangular({-1, 0.5, 2}, 1e4, -0.6, 0.9, "long, backward", 26);
}

TEST(VrlSampling, WeightedEquiangularSamplesThePhaseProduct) {
  // The estimate of int HG HG / (h^2 + (t - t_c)^2) dt over [0, 3] has far
  // less variance with the weighted angle than with the uniform one.
  const Vec3 o{0, 0, 0}, d{1, 0, 0}, c{1, 0.4, 0}, vrl_dir = Normalize(Vec3(1, -0.3, 0));
  const EquiangularSampler base(o, d, 0, 3, c);
  const Vec3 n = Normalize(o + d * base.foot() - c);
  const double a = Dot(vrl_dir, n), b = Dot(vrl_dir, d), g = 0.9;
  auto f = [&](double t) {
    const Vec3 w = Normalize(o + d * t - c);  // direction of travel from c
    return HenyeyGreenstein(Dot(vrl_dir, w), g) * HenyeyGreenstein(Dot(w, -d), g) /
           LengthSquared(o + d * t - c);
  };
  const WeightedEquiangularSampler weighted(base, [&](double sin_t, double cos_t) {
    return HenyeyGreenstein(a * cos_t + b * sin_t, g) * HenyeyGreenstein(-sin_t, g);
  });
  double exact = 0;
  const auto edges = PeakEdgesAround(0, 3, base.foot(), 1e-6, 30);
  for (size_t i = 0; i + 1 < edges.size(); ++i) exact += AdaptiveSimpson(f, edges[i], edges[i + 1], 1e-12);
  double var[2];
  for (int k = 0; k < 2; ++k) {
    double sum = 0, sum2 = 0;
    const int n_samples = 100'000;
    for (int i = 0; i < n_samples; ++i) {
      Rng rng(61, uint64_t(k), uint64_t(i));
      const double u = rng.Uniform();
      const double t = k == 0 ? base.Sample(u) : weighted.Sample(u);
      const double x = f(t) / (k == 0 ? base.Pdf(t) : weighted.Pdf(t));
      sum += x;
      sum2 += x * x;
    }
    const double mean = sum / n_samples;
    var[k] = sum2 / n_samples - mean * mean;
    const double se = std::sqrt(var[k] / n_samples);
    std::cout << (k == 0 ? "uniform angle: " : "weighted angle: ") << mean << " +- " << se << " vs " << exact
              << "\n";
    EXPECT_NEAR(mean, exact, 4 * se) << k;
  }
  EXPECT_LT(var[1], 0.25 * var[0]);
}

TEST(VrlSamplingChi2, EquiangularInfiniteNormalised) {
  const EquiangularSampler s({0, 0, 0}, {1, 0, 0}, 0, kInf, {2, 0.5, 0});
  // Mass on [0, inf) by the substitution t = 2 + 0.5 tan(theta).
  const double mass =
      AdaptiveSimpson([&](double th) { return s.Pdf(2 + 0.5 * std::tan(th)) * 0.5 / Sqr(std::cos(th)); },
                      std::atan2(-2, 0.5), kPi / 2 - 1e-9, 1e-12);
  EXPECT_NEAR(mass, 1.0, 1e-6);
  Rng rng(5, 0, 0);
  for (int i = 0; i < 1000; ++i) {
    const double t = s.Sample(rng.Uniform());
    EXPECT_TRUE(t >= 0 && std::isfinite(t) && s.Pdf(t) > 0);
  }
}

void TestTruncatedExp(double sigma, double tmax, uint64_t seed) {
  const TruncatedExpSampler s(sigma, tmax);
  ASSERT_TRUE(s.valid());
  ExpectPass(IntervalChi2Test([&](Rng& rng) { return std::optional(s.Sample(rng.Uniform())); },
                              [&](double t) { return s.Pdf(t); }, UniformEdges(0, tmax, 40),
                              Options("TruncatedExp sigma=" + std::to_string(sigma), seed)));
}

TEST(VrlSamplingChi2, TruncatedExponential) {
  TestTruncatedExp(2.0, 1.5, 31);
  TestTruncatedExp(1e-3, 2.0, 32);  // nearly uniform
  TestTruncatedExp(0.0, 2.0, 33);   // uniform fallback
}

// The joint estimator of I = int_0^L int_0^S du dv / d(u, v)^2 (the geometry
// of eq. 3 without media or phase) against quadrature: the inner integral is
// (atan((S - u_v) / h) - atan(-u_v / h)) / h, h and u_v of the VRL point.
void TestJointEstimator(const Lines& l, double s_len, const std::string& name, uint64_t seed) {
  const VrlPointSampler vs(l.o, l.d, l.p, l.w, l.length);
  auto inner = [&](double v) {
    const Vec3 x = l.p + l.w * v - l.o;
    const double uv = Dot(x, l.d);
    const double h = Length(x - l.d * uv);
    return (std::atan2(s_len - uv, h) - std::atan2(-uv, h)) / h;
  };
  double exact = 0;
  const auto edges = PeakEdgesAround(0, l.length, vs.closest(), 1e-6, 30);
  for (size_t i = 0; i + 1 < edges.size(); ++i)
    exact += AdaptiveSimpson(inner, edges[i], edges[i + 1], 1e-11);
  const int n = 200'000;
  double sum = 0, sum2 = 0, max_weight = 0;
  for (int i = 0; i < n; ++i) {
    Rng rng(seed, 0, uint64_t(i));
    const double v = vs.Sample(rng.Uniform());
    const Vec3 x = l.p + l.w * v;
    const EquiangularSampler es(l.o, l.d, 0, s_len, x);
    const double u = es.Sample(rng.Uniform());
    const double wgt = 1.0 / (LengthSquared(x - (l.o + l.d * u)) * vs.Pdf(v) * es.Pdf(u));
    ASSERT_TRUE(std::isfinite(wgt)) << name;
    sum += wgt;
    sum2 += wgt * wgt;
    max_weight = std::max(max_weight, wgt);
  }
  const double mean = sum / n, se = std::sqrt((sum2 / n - mean * mean) / n);
  std::cout << "joint " << name << ": " << mean << " +- " << se << " vs " << exact << ", max weight "
            << max_weight << "\n";
  EXPECT_NEAR(mean, exact, 4 * se + 1e-9 * exact) << name;
  EXPECT_LT(se, 0.01 * exact) << name;
  // Weights are bounded: the joint pdf cancels 1/d^2 up to the angular
  // ranges, (A1 - A0)(theta1 - theta0) / sin(theta) (or L pi / h when parallel).
  EXPECT_LT(max_weight, 50 * exact) << name;
}

TEST(VrlSampling, JointEstimatorSkew) { TestJointEstimator(kSkew, 3, "skew", 41); }
TEST(VrlSampling, JointEstimatorNearParallel) { TestJointEstimator(kNearParallel, 3, "near parallel", 42); }
TEST(VrlSampling, JointEstimatorParallel) { TestJointEstimator(kParallel, 3, "parallel", 43); }

TEST(VrlSampling, DegenerateInputsStayFinite) {
  // Zero-length VRL, zero-length camera segment, coincident lines.
  const VrlPointSampler zero({0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 1, 0}, 0);
  EXPECT_EQ(zero.Pdf(0.5), 0);
  const EquiangularSampler empty({0, 0, 0}, {1, 0, 0}, 1, 1, {0, 1, 0});
  EXPECT_FALSE(empty.valid());
  const VrlPointSampler same({0, 0, 0}, {1, 0, 0}, {0.5, 0, 0}, {1, 0, 0}, 2);
  EXPECT_TRUE(same.uniform());
  const double v = same.Sample(0.3);
  const EquiangularSampler on({0, 0, 0}, {1, 0, 0}, 0, 3, Vec3(0.5 + v, 0, 0));
  const double u = on.Sample(0.6);
  EXPECT_TRUE(std::isfinite(u) && std::isfinite(on.Pdf(u)) && on.Pdf(u) > 0);
}

}  // namespace
}  // namespace haze::stat
