// vrl_ms (VRL + segment tables, PHYSICS.md "How integrators use them"):
// (a) its order layers below m are bitwise vrl's (same seeds: the exact part
//     samples the same light paths with the same per-VRL uniforms);
// (b) its "ms" layer against volpath's orders >= m in an infinite medium
//     (camera and a small lamp inside), for m = 3, 4, 5, and its orders >= 3
//     on a thick (20 mfp) and a thin (5 mfp) albedo-0.99 sphere: within a
//     stated tolerance, and a bias that grows when thin;
// (c) the table part's 1D estimator is unbiased with respect to the table,
//     follows the sigma_t scaling law and is linear in the source power.
// Tables are small (grid 16 x 32 x 8 x 6, 2^16 photons, render_helpers.h)
// and cached in a temporary directory.
#include <cmath>
#include <iostream>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "engine/core/rng.h"
#include "integrators/vrl/vrl_ms_gather.h"
#include "mstables/table_set.h"
#include "tests/common/temp_dir.h"
#include "tests/physics/ms_test_scenes.h"
#include "tests/physics/render_helpers.h"

namespace haze::test {
namespace {

// Bias of the small tables in the infinite-medium test, measured with
// 200000 volpath and 12 x 64 vrl_ms passes: ms / volpath = 0.978, 0.982,
// 0.984 (+- 0.004) for m = 3, 4, 5 (grid interpolation and photon noise of
// 2^16-photon 16 x 32 x 8 x 6 tables; the lamp's shadow is below that).
constexpr double kTableBias = 0.03;

TEST(VrlMs, OrderLayersBelowMAreBitwiseVrls) {
  TempDir dir;
  const std::string scene = ChromaticSphere();
  for (int m : {3, 4}) {
    const std::map<std::string, std::string> common{{"vrl_paths", "48"}};
    const Rendered vrl = Render(scene, "vrl", 3, common, 500, 0, m);
    auto ms_params = common;
    ms_params["ms_order"] = std::to_string(m);
    const MsRendered ms = RenderMs(scene, "vrl_ms", 3, ms_params, 500, m, dir.str());
    const FilmLayout& layout = ms.film.layout();
    ASSERT_EQ(layout.LayerName(layout.MsLayer()), "ms");
    for (int k = 0; k < m; ++k) {
      const int l = layout.OrderLayer(k);
      ASSERT_EQ(vrl.film.layout().LayerName(l), layout.LayerName(l));
      EXPECT_GT(ImageMean(ms.film, l, 1).mean, 0) << "m " << m << " " << layout.LayerName(l);
      for (int p = 0; p < layout.num_pixels(); ++p)
        ASSERT_EQ(vrl.film.Mean(l, p), ms.film.Mean(l, p))
            << "m " << m << " " << layout.LayerName(l) << " pixel " << p;
    }
    EXPECT_GT(ImageMean(ms.film, layout.MsLayer(), 1).mean, 0) << "m " << m;
    EXPECT_EQ(ms.film.discarded(), 0);
  }
}

TEST(VrlMs, RefusesWithoutTablesAndPartialOrderRanges) {
  const std::string scene = ChromaticSphere();
  const IntegratorEntry& entry = FindIntegrator("vrl_ms");
  EXPECT_TRUE(entry.uses_ms_tables);
  const auto s = SceneFromJson(scene);
  RenderSettings settings;
  settings.layout = FilmLayout(16, 16, 3, true);
  EXPECT_THROW(entry.factory(*s, settings, ResolveParams(entry, {})), std::invalid_argument);
  // max_order 4 would cut the table (orders >= 3) in the middle.
  TempDir dir;
  EXPECT_THROW(RenderMs(scene, "vrl_ms", 1, {{"max_order", "4"}}, 1, 3, dir.str()), std::invalid_argument);
  // max_order 2: the table part is off, the layer stays empty.
  const MsRendered r =
      RenderMs(scene, "vrl_ms", 1, {{"max_order", "2"}, {"vrl_paths", "8"}}, 1, 3, dir.str());
  EXPECT_EQ(ImageMean(r.film, r.film.layout().MsLayer(), 1).mean, 0);
}

// Image mean of one layer over `seeds` renders, error from their spread
// (all pixels of a pass share its VRLs).
Estimate SeedMean(const std::string& scene, int m, int seeds, int passes, const std::string& cache_dir) {
  SampleMean mean;
  for (int s = 0; s < seeds; ++s) {
    const MsRendered r =
        RenderMs(scene, "vrl_ms", passes, {{"ms_order", std::to_string(m)}, {"vrl_paths", "64"}},
                 700 + uint64_t(s), 3, cache_dir);
    EXPECT_EQ(r.film.discarded(), 0);
    mean.Add(ImageMean(r.film, r.film.layout().MsLayer(), 1).mean);
  }
  return mean.Get();
}

TEST(VrlMs, MsLayerMatchesVolPathOrdersAboveMInAnInfiniteMedium) {
  TempDir dir;
  const std::string scene = InfiniteMedium(20);
  // One volpath run for orders >= 3 with layers order.3, order.4, order.5plus.
  const Rendered vp = Render(scene, "volpath", 40000, {{"min_order", "3"}}, 800, 0, 5);
  const FilmLayout& layout = vp.film.layout();
  double previous = kInf;
  for (int m : {3, 4, 5}) {
    const Estimate ms = SeedMean(scene, m, 12, 16, dir.str());
    // Orders >= m: the sum of layers; the layers of one pass are correlated,
    // so their standard errors add (an upper bound).
    Estimate ref;
    for (int l = layout.OrderLayer(m); l <= layout.OrderLayer(5); ++l) {
      const Estimate e = ImageMean(vp.film, l, 1);
      ref.mean += e.mean;
      ref.se += e.se;
    }
    const double se = std::hypot(ms.se, ref.se);
    std::cout << "m " << m << ": ms layer " << ms.mean << " +- " << ms.se << ", volpath orders >= m "
              << ref.mean << " +- " << ref.se << ", ratio " << ms.mean / ref.mean << "\n";
    EXPECT_LT(se, 0.02 * ref.mean) << "m " << m << ": too noisy to be a test";
    EXPECT_NEAR(ms.mean, ref.mean, 4 * se + kTableBias * ref.mean) << "m " << m;
    EXPECT_LT(ms.mean, previous) << "m " << m;
    previous = ms.mean;
  }
}

// Orders >= 3 on the sphere's centre: vrl_ms's ms layer plus its
// order.3plus (light that reached the camera-side event from a surface,
// path-traced), over many seeds (their spread gives the error: a pass's
// pixels share its light paths), against volpath's order.3plus.
TableBias OrdersAboveTwoOnTheSphere(double radius_mfp, const std::string& cache_dir) {
  const std::string scene = DenseSphere(radius_mfp);
  TableBias out;
  out.volpath = VolPathOrdersAboveTwo(scene);
  // Many seeds: a pass's VRLs make a heavy-tailed estimate (a VRL grazing
  // the camera rays' entry), and 8 seeds misjudged its spread by 2x.
  constexpr int kSeeds = 32;
  SampleMean mean;
  for (int s = 0; s < kSeeds; ++s) {
    const MsRendered r = RenderMs(scene, "vrl_ms", 192, {{"ms_order", "3"}, {"table_photons", "262144"}},
                                  820 + uint64_t(s), 3, cache_dir, TableGrid());
    const FilmLayout& layout = r.film.layout();
    mean.Add(SphereCentre(r.film, layout.MsLayer()).mean + SphereCentre(r.film, layout.OrderLayer(3)).mean);
  }
  out.method = mean.Get();
  std::cout << "sphere of radius " << radius_mfp << " mfp, orders >= 3: vrl_ms " << out.method.mean << " +- "
            << out.method.se << ", volpath " << out.volpath.mean << " +- " << out.volpath.se << ", bias "
            << 100 * out.RelativeBias() << " +- " << 100 * out.RelativeError() << " %\n";
  return out;
}

TEST(VrlMs, OrdersAboveTwoMatchVolPathOnAThickSphereAndTheBiasGrowsWhenThin) {
  // m = 3, default table grid, halfspace boundary. 20 mfp (40 across,
  // albedo 0.99): the tables' regime, within kThickTolerance. 5 mfp, less
  // than the diffusion length (5.8 mfp): light leaves on every side, no
  // plane describes the boundary, and the bias must show (docs/ms-boundary.md
  // measured +26 % over the whole sphere).
  constexpr double kThickTolerance = 0.05;
  TempDir dir;
  const TableBias thick = OrdersAboveTwoOnTheSphere(20, dir.str());
  const TableBias thin = OrdersAboveTwoOnTheSphere(5, dir.str());
  EXPECT_LT(thick.RelativeError(), 0.02) << "too noisy to be a test";
  EXPECT_LT(std::abs(thick.RelativeBias()), kThickTolerance + 4 * thick.RelativeError());
  EXPECT_GT(thin.RelativeBias() - thick.RelativeBias(),
            4 * std::hypot(thin.RelativeError(), thick.RelativeError()));
}

TEST(VrlMs, MsLayerIsLinearInTheLightsPower) {
  TempDir dir;
  const std::map<std::string, std::string> params{{"vrl_paths", "32"}};
  const MsRendered one = RenderMs(InfiniteMedium(10), "vrl_ms", 2, params, 42, 3, dir.str());
  const MsRendered two = RenderMs(InfiniteMedium(20), "vrl_ms", 2, params, 42, 3, dir.str());
  const FilmLayout& layout = one.film.layout();
  double total = 0;
  for (int p = 0; p < layout.num_pixels(); ++p) {
    const RGB a = one.film.Mean(layout.MsLayer(), p), b = two.film.Mean(layout.MsLayer(), p);
    total += a[1];
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(b[c], 2 * a[c], 1e-6 * a[c]) << "pixel " << p;
  }
  EXPECT_GT(total, 0);
}

// The camera-side estimator alone, on one table in optical units.
class MsSegmentEstimator : public MsTableFixture<SourceType::kSegment> {
 protected:
  // A source segment passing the camera ray at about 0.4 mfp, starting off it.
  const Vec3 p_{0.5, 0.2, 1.0}, w_ = Normalize(Vec3(-0.4, 0.1, 1.0)), o_{0, 0, 0}, d_{0, 0, 1};
  const double chord_ = 3, tmax_ = 6;
};

TEST_F(MsSegmentEstimator, IsUnbiasedWithRespectToTheTable) {
  // Reference: midpoint rule on 2e5 points (the integrand is bounded for m >= 3).
  constexpr int kPoints = 200000;
  double reference = 0;
  const double dt = tmax_ / kPoints;
  for (int i = 0; i < kPoints; ++i) {
    const double t = (i + 0.5) * dt;
    reference += std::exp(-t) * table_->LookupSegment(p_, w_, chord_, 1.0, o_ + d_ * t, -d_) * dt;
  }
  ASSERT_GT(reference, 0);
  Rng rng(3, 0, 0);
  constexpr int kSamples = 40000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < kSamples; ++i) {
    const double u_pick = rng.Uniform(), u_t = rng.Uniform();
    const double v = EstimateMsSegment(Tables(1), p_, w_, chord_, RGB(1), o_, d_, tmax_, u_pick, u_t)[1];
    ASSERT_TRUE(std::isfinite(v) && v >= 0);
    sum += v;
    sum2 += v * v;
  }
  const double mean = sum / kSamples, se = std::sqrt((sum2 / kSamples - mean * mean) / (kSamples - 1));
  std::cout << "1D integral: estimator " << mean << " +- " << se << ", quadrature " << reference << "\n";
  EXPECT_LT(se, 0.01 * reference) << "too noisy to be a test";
  EXPECT_NEAR(mean, reference, 4 * se);
}

TEST_F(MsSegmentEstimator, FollowsTheSigmaTScalingLawAndIsLinearInPower) {
  // The same optical configuration at sigma_t = 0.5 and 2 (lengths / sigma_t):
  // S scales as sigma_t^3, dt as 1 / sigma_t, so the integral as sigma_t^2.
  Rng rng(4, 0, 0);
  for (int i = 0; i < 200; ++i) {
    const double u_pick = rng.Uniform(), u_t = rng.Uniform();
    const double unit = EstimateMsSegment(Tables(1), p_, w_, chord_, RGB(1), o_, d_, tmax_, u_pick, u_t)[0];
    for (double sigma : {0.5, 2.0}) {
      const double scaled = EstimateMsSegment(Tables(sigma), p_ / sigma, w_, chord_ / sigma, RGB(1), o_, d_,
                                              tmax_ / sigma, u_pick, u_t)[0];
      EXPECT_NEAR(scaled, sigma * sigma * unit, 1e-9 * unit + 1e-300)
          << "sigma_t " << sigma << " sample " << i;
    }
    // Per channel: power (1, 2, 0.5); the per-channel path agrees with the shared one.
    MsMediumTables per_channel = Tables(1);
    per_channel.shared = false;
    const RGB c = EstimateMsSegment(per_channel, p_, w_, chord_, RGB(1, 2, 0.5), o_, d_, tmax_, u_pick, u_t);
    EXPECT_NEAR(c[0], unit, 1e-12 * unit);
    EXPECT_NEAR(c[1], 2 * unit, 1e-12 * unit);
    EXPECT_NEAR(c[2], 0.5 * unit, 1e-12 * unit);
  }
  // A channel without a table (it does not scatter) adds nothing.
  MsMediumTables missing = Tables(1);
  missing.shared = false;
  missing.table[2] = nullptr;
  EXPECT_EQ(EstimateMsSegment(missing, p_, w_, chord_, RGB(1), o_, d_, tmax_, 0.3, 0.4)[2], 0.0);
}

}  // namespace
}  // namespace haze::test
