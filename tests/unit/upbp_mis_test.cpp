// UPBP's extended MIS (integrators/upbp/upbp_mis.h) over randomly generated
// paths: the weights of all techniques that can sample a path sum to 1, and
// without delta vertices each weight is the heuristic over the techniques'
// plain density products (the definitions, not the ratio walk); the
// per-subpath prefix sums leave every weight as the full walk gives it.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "engine/core/rng.h"
#include "integrators/upbp/upbp_mis.h"

namespace haze::upbp {
namespace {

constexpr Estimator kAll[] = {kBpt, kSurf, kPp3d, kPb2d, kBb1d};

std::vector<Technique> AllTechniques(int n) {
  std::vector<Technique> t;
  for (int s = 0; s < n; ++s) t.push_back({kBpt, s});
  for (Estimator e : kAll)
    if (e != kBpt)
      for (int i = 0; i < n; ++i) t.push_back({e, i});
  return t;
}

double LogUniform(Rng& rng, double lo, double hi) { return lo * std::pow(hi / lo, rng.Uniform()); }

std::vector<MisVertex> RandomPath(Rng& rng, int n, bool allow_delta) {
  std::vector<MisVertex> path(static_cast<size_t>(n));
  for (int j = 0; j < n; ++j) {
    MisVertex& v = path[size_t(j)];
    v.pl = LogUniform(rng, 1e-3, 1e3);
    v.pc = LogUniform(rng, 1e-3, 1e3);
    const bool interior = j > 0 && j < n - 1;
    v.medium = interior && rng.Uniform() < 0.6;
    if (v.medium) {
      v.l_beam = LogUniform(rng, 0.1, 10);
      v.c_beam = LogUniform(rng, 0.1, 10);
      v.sin_theta = rng.Uniform();
    }
    if (allow_delta && interior && !v.medium && rng.Uniform() < 0.3) v.specular = true;
  }
  if (allow_delta) {
    path[0].delta_light = rng.Uniform() < 0.3;
    // A specular vertex makes its neighbours' densities from its side deltas (0 here).
    for (int j = 1; j < n - 1; ++j) {
      if (!path[size_t(j)].specular) continue;
      path[size_t(j + 1)].pl = 0;
      path[size_t(j - 1)].pc = 0;
    }
    if (path[0].delta_light) path[0].pc = 0;
  }
  return path;
}

MisSettings RandomSettings(Rng& rng, unsigned estimators, double exponent) {
  MisSettings s;
  s.estimators = estimators;
  s.exponent = exponent;
  s.light_tracing_count = LogUniform(rng, 0.1, 10);
  s.surf_factor = LogUniform(rng, 1e-2, 1e2);
  s.pp3d_factor = LogUniform(rng, 1e-2, 1e2);
  s.pb2d_factor = LogUniform(rng, 1e-2, 1e2);
  s.bb1d_factor = LogUniform(rng, 1e-2, 1e2);
  return s;
}

// A random path of 2..13 vertices (delta vertices allowed) with random
// estimators, heuristic and factors.
struct RandomCase {
  int n = 0;
  std::vector<MisVertex> path;
  MisSettings settings;
};
RandomCase MakeRandomCase(Rng& rng) {
  RandomCase c;
  c.n = 2 + int(rng.UniformInt(12));
  c.path = RandomPath(rng, c.n, /*allow_delta=*/true);
  const unsigned estimators = 1 + rng.UniformInt(31);
  const double exponent = std::array<double, 3>{0, 1, 2}[rng.UniformInt(3)];
  c.settings = RandomSettings(rng, estimators, exponent);
  return c;
}

TEST(UpbpMis, WeightsOfAllTechniquesSumToOne) {
  Rng rng(11, 0, 0);
  int checked = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const auto [n, path, settings] = MakeRandomCase(rng);
    double sum = 0;
    int valid = 0;
    for (const Technique& t : AllTechniques(n)) {
      const double w = MisWeight(path.data(), n, t, settings);
      EXPECT_GE(w, 0);
      if (!TechniqueValid(path.data(), n, t, settings)) {
        EXPECT_EQ(w, 0) << "an invalid technique got weight";
      } else {
        ++valid;
      }
      sum += w;
    }
    if (valid == 0) continue;
    ++checked;
    ASSERT_NEAR(sum, 1.0, 1e-10) << "trial " << trial << ", n " << n << ", estimators " << settings.estimators
                                 << ", exponent " << settings.exponent;
  }
  EXPECT_GT(checked, 3000);
}

TEST(UpbpMis, WeightIsTheHeuristicOverPlainDensityProducts) {
  Rng rng(12, 0, 0);
  for (int trial = 0; trial < 2000; ++trial) {
    const int n = 2 + int(rng.UniformInt(10));
    const auto path = RandomPath(rng, n, /*allow_delta=*/false);
    const unsigned estimators = 1 + rng.UniformInt(31);
    for (double exponent : {1.0, 2.0}) {
      const MisSettings settings = RandomSettings(rng, estimators, exponent);
      const auto techniques = AllTechniques(n);
      double sum = 0;
      for (const Technique& t : techniques)
        if (TechniqueValid(path.data(), n, t, settings))
          sum += std::pow(TechniqueDensity(path.data(), n, t, settings), exponent);
      for (const Technique& t : techniques) {
        if (!TechniqueValid(path.data(), n, t, settings)) continue;
        const double expected = std::pow(TechniqueDensity(path.data(), n, t, settings), exponent) / sum;
        ASSERT_NEAR(MisWeight(path.data(), n, t, settings), expected, 1e-9 * std::max(1.0, expected))
            << "trial " << trial << " technique " << EstimatorName(t.estimator) << " " << t.index;
      }
    }
  }
}

TEST(UpbpMis, NoMergeOrConnectionAtASpecularVertex) {
  // light - medium - glass - medium - camera
  std::vector<MisVertex> path(5);
  for (auto& v : path) v.pl = v.pc = 1;
  path[1].medium = path[3].medium = true;
  path[1].l_beam = path[1].c_beam = path[3].l_beam = path[3].c_beam = 1;
  path[1].sin_theta = path[3].sin_theta = 0.5;
  path[2].specular = true;
  MisSettings settings;
  settings.estimators = kBpt | kSurf | kPp3d | kPb2d | kBb1d;
  settings.surf_factor = settings.pp3d_factor = settings.pb2d_factor = settings.bb1d_factor = 1;
  EXPECT_FALSE(TechniqueValid(path.data(), 5, {kBpt, 2}, settings));  // connects x1 - x2
  EXPECT_FALSE(TechniqueValid(path.data(), 5, {kBpt, 3}, settings));  // connects x2 - x3
  EXPECT_FALSE(TechniqueValid(path.data(), 5, {kSurf, 2}, settings));
  EXPECT_TRUE(TechniqueValid(path.data(), 5, {kPp3d, 3}, settings));
  EXPECT_FALSE(TechniqueValid(path.data(), 5, {kPp3d, 2}, settings));
  EXPECT_FALSE(TechniqueValid(path.data(), 5, {kPp3d, 0}, settings));  // not at the light
  EXPECT_FALSE(TechniqueValid(path.data(), 5, {kBb1d, 4}, settings));  // not at the camera
  // Only BPT on: an equal split between its 3 valid techniques under equal densities.
  settings.estimators = kBpt;
  settings.exponent = 0;
  EXPECT_DOUBLE_EQ(MisWeight(path.data(), 5, {kBpt, 1}, settings), 1.0 / 3.0);
}

TEST(UpbpMis, PrefixSumsGiveTheFullWalksWeights) {
  Rng rng(13, 0, 0);
  int compared = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const auto [n, path, settings] = MakeRandomCase(rng);
    // The light subpath is the path itself, the camera subpath the path reversed.
    std::vector<double> light_sums(static_cast<size_t>(n)), camera_sums(static_cast<size_t>(n));
    const std::vector<MisVertex> camera(path.rbegin(), path.rend());
    LightPrefixSums(path.data(), n, settings, light_sums.data());
    CameraPrefixSums(camera.data(), n, settings, camera_sums.data());
    for (const Technique& t : AllTechniques(n)) {
      if (!TechniqueValid(path.data(), n, t, settings)) continue;
      const int s_ref = t.estimator == kBpt ? t.index : t.index + 1;
      // Any cut short of the technique's split (k < s_ref, n - t_cut > s_ref)
      // whose camera part stays off the light vertex (n - t_cut >= 2).
      MisPrefix prefix;
      prefix.light_cut = int(rng.UniformInt(uint32_t(s_ref + 1))) - 1;
      if (prefix.light_cut >= 0) prefix.light_sum = light_sums[size_t(prefix.light_cut)];
      prefix.camera_cut = int(rng.UniformInt(uint32_t(std::min(n - s_ref, n - 1))));
      if (prefix.camera_cut > 0) prefix.camera_sum = camera_sums[size_t(prefix.camera_cut - 1)];
      // Entries the prefix stands for must not be read: poison them.
      std::vector<MisVertex> poisoned = path;
      for (int j = 0; j < n; ++j)
        if (j < prefix.light_cut || j >= n - prefix.camera_cut) {
          MisVertex& v = poisoned[size_t(j)];
          v.pl = v.pc = v.l_beam = v.c_beam = v.sin_theta = NAN;
        }
      const double full = MisWeight(path.data(), n, t, settings);
      ASSERT_NEAR(MisWeight(poisoned.data(), n, t, settings, prefix), full, 1e-12 * std::max(1.0, full))
          << "trial " << trial << ", n " << n << ", technique " << EstimatorName(t.estimator) << " "
          << t.index << ", cuts " << prefix.light_cut << " / " << prefix.camera_cut;
      compared += prefix.light_cut >= 0 || prefix.camera_cut > 0;
    }
  }
  EXPECT_GT(compared, 20000);
}

}  // namespace
}  // namespace haze::upbp
