// upbp_ms (UPBP + point tables, PHYSICS.md "How integrators use them"):
// (a) its order layers below m are bitwise those of upbp limited to
//     max_order m - 1 (same seeds: the table part draws its random numbers
//     last);
// (b) its "ms" layer against volpath's orders >= m in an infinite medium
//     (camera and a small lamp inside), for m = 3, 4, 5, and its orders >= 3
//     on a thick (20 mfp) and a thin (5 mfp) albedo-0.99 sphere: within a
//     stated tolerance, and a bias that grows when thin;
// (c) the table part's 1D estimator is unbiased with respect to the table,
//     follows the point source's sigma_t scaling law and is linear in the
//     source power;
// (d) refusals, and determinism across thread counts.
// Tables are small (grid 16 x 32 x 8 x 6, 2^16 photons, render_helpers.h)
// and cached in a temporary directory.
#include <cmath>
#include <iostream>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "engine/core/rng.h"
#include "integrators/upbp/upbp_ms_gather.h"
#include "mstables/table_set.h"
#include "tests/common/temp_dir.h"
#include "tests/physics/ms_test_scenes.h"
#include "tests/physics/render_helpers.h"

namespace haze::test {
namespace {

// Small radii (0.5 % of the scene's bounding radius) as in upbp_test.cpp.
const std::map<std::string, std::string> kSmallRadii{{"radius", "0.005"}};

std::map<std::string, std::string> With(std::map<std::string, std::string> base,
                                        const std::map<std::string, std::string>& more) {
  for (const auto& [k, v] : more) base[k] = v;
  return base;
}

TEST(UpbpMs, OrderLayersBelowMAreBitwiseUpbps) {
  TempDir dir;
  const std::string scene = ChromaticSphere();
  for (int m : {3, 4}) {
    const auto params = With(kSmallRadii, {{"light_paths", "100"}});
    const Rendered up =
        Render(scene, "upbp", 2, With(params, {{"max_order", std::to_string(m - 1)}}), 500, 0, m);
    const MsRendered ms =
        RenderMs(scene, "upbp_ms", 2, With(params, {{"ms_order", std::to_string(m)}}), 500, m, dir.str());
    const FilmLayout& layout = ms.film.layout();
    ASSERT_EQ(layout.LayerName(layout.MsLayer()), "ms");
    for (int k = 0; k <= m; ++k) {  // order.m(plus) is empty in both
      const int l = layout.OrderLayer(k);
      ASSERT_EQ(up.film.layout().LayerName(l), layout.LayerName(l));
      if (k < m) {
        EXPECT_GT(ImageMean(ms.film, l, 1).mean, 0) << "m " << m << " " << layout.LayerName(l);
      }
      for (int p = 0; p < layout.num_pixels(); ++p)
        ASSERT_EQ(up.film.Mean(l, p), ms.film.Mean(l, p))
            << "m " << m << " " << layout.LayerName(l) << " pixel " << p;
    }
    EXPECT_GT(ImageMean(ms.film, layout.MsLayer(), 1).mean, 0) << "m " << m;
    EXPECT_EQ(ms.film.discarded(), 0);
  }
}

TEST(UpbpMs, RefusesWithoutTablesAndPartialOrderRanges) {
  const std::string scene = ChromaticSphere();
  const IntegratorEntry& entry = FindIntegrator("upbp_ms");
  EXPECT_TRUE(entry.uses_ms_tables);
  EXPECT_TRUE(entry.uses_point_tables);
  EXPECT_FALSE(entry.uses_segment_tables);
  const auto s = SceneFromJson(scene);
  RenderSettings settings;
  settings.layout = FilmLayout(16, 16, 3, true, entry.extra_layers);
  EXPECT_THROW(entry.factory(*s, settings, ResolveParams(entry, {})), std::invalid_argument);
  TempDir dir;
  // max_order 4 would cut the table (orders >= 3) in the middle.
  EXPECT_THROW(RenderMs(scene, "upbp_ms", 1, {{"max_order", "4"}}, 1, 3, dir.str()), std::invalid_argument);
  // max_order 2: the table part is off, the layer stays empty.
  const MsRendered r =
      RenderMs(scene, "upbp_ms", 1, {{"max_order", "2"}, {"light_paths", "50"}}, 1, 3, dir.str());
  EXPECT_EQ(ImageMean(r.film, r.film.layout().MsLayer(), 1).mean, 0);
  EXPECT_GT(ImageMean(r.film, r.film.layout().OrderLayer(2), 1).mean, 0);
}

TEST(UpbpMs, DeterministicAcrossThreadCounts) {
  TempDir dir;
  const std::string scene = ChromaticSphere();
  const auto params = With(kSmallRadii, {{"light_paths", "300"}, {"ms_sources", "7"}});
  auto render = [&](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
    return RenderMs(scene, "upbp_ms", 2, params, 64, 3, dir.str());
  };
  const MsRendered one = render(1), two = render(2);
  EXPECT_TRUE(one.film.SameState(two.film));
  EXPECT_GT(ImageMean(one.film, one.film.layout().MsLayer(), 1).mean, 0);
}

// Image mean of the ms layer over `seeds` renders, error from their spread
// (all pixels of a pass share its sources).
Estimate SeedMean(const std::string& scene, const std::map<std::string, std::string>& params, int seeds,
                  int passes, const std::string& cache_dir) {
  SampleMean mean;
  for (int s = 0; s < seeds; ++s) {
    const MsRendered r = RenderMs(scene, "upbp_ms", passes, params, 700 + uint64_t(s), 3, cache_dir);
    EXPECT_EQ(r.film.discarded(), 0);
    mean.Add(ImageMean(r.film, r.film.layout().MsLayer(), 1).mean);
  }
  return mean.Get();
}

TEST(UpbpMs, MsLayerMatchesVolPathOrdersAboveMInAnInfiniteMedium) {
  TempDir dir;
  const std::string scene = InfiniteMedium(20);
  const Rendered vp = Render(scene, "volpath", 40000, {{"min_order", "3"}}, 800, 0, 5);
  const FilmLayout& layout = vp.film.layout();
  double previous = kInf;
  for (int m : {3, 4, 5}) {
    // Only the table part is compared: the UPBP part (orders < m) is upbp's.
    const auto params = With(kSmallRadii, {{"ms_order", std::to_string(m)}, {"light_paths", "512"}});
    const Estimate ms = SeedMean(scene, params, 8, 8, dir.str());
    Estimate ref;  // orders >= m; one pass's layers are correlated, so their errors add (a bound)
    for (int l = layout.OrderLayer(m); l <= layout.OrderLayer(5); ++l) {
      const Estimate e = ImageMean(vp.film, l, 1);
      ref.mean += e.mean;
      ref.se += e.se;
    }
    const double se = std::hypot(ms.se, ref.se);
    std::cout << "m " << m << ": ms layer " << ms.mean << " +- " << ms.se << ", volpath orders >= m "
              << ref.mean << " +- " << ref.se << ", ratio " << ms.mean / ref.mean << "\n";
    EXPECT_LT(se, 0.02 * ref.mean) << "m " << m << ": too noisy to be a test";
    EXPECT_NEAR(ms.mean, ref.mean, 4 * se + 0.03 * ref.mean) << "m " << m;
    EXPECT_LT(ms.mean, previous) << "m " << m;
    previous = ms.mean;
  }
}

// Orders >= 3 on the sphere's centre: upbp_ms's ms layer (UPBP renders no
// order >= m) over `seeds` renders (their spread gives the error: a pass's
// pixels share its light paths), against volpath's order.3plus.
TableBias OrdersAboveTwoOnTheSphere(double radius_mfp, bool glass, const std::string& cache_dir) {
  const std::string scene = DenseSphere(radius_mfp, glass);
  TableBias out;
  out.volpath = VolPathOrdersAboveTwo(scene);
  constexpr int kSeeds = 16;
  SampleMean mean;
  for (int s = 0; s < kSeeds; ++s) {
    const MsRendered r =
        RenderMs(scene, "upbp_ms", 256, With(kSmallRadii, {{"ms_order", "3"}, {"table_photons", "262144"}}),
                 820 + uint64_t(s), 3, cache_dir, TableGrid());
    mean.Add(SphereCentre(r.film, r.film.layout().MsLayer()).mean);
  }
  out.method = mean.Get();
  std::cout << (glass ? "glass" : "index-matched") << " sphere of radius " << radius_mfp << " mfp, "
            << "orders >= 3: upbp_ms " << out.method.mean << " +- " << out.method.se << ", volpath "
            << out.volpath.mean << " +- " << out.volpath.se << ", bias " << 100 * out.RelativeBias() << " +- "
            << 100 * out.RelativeError() << " %\n";
  return out;
}

TEST(UpbpMs, OrdersAboveTwoMatchVolPathOnAThickSphereAndTheBiasGrowsWhenThin) {
  // m = 3, default table grid, halfspace boundary, index-matched. 20 mfp
  // (40 across, albedo 0.99): the tables' regime, within kThickTolerance.
  // 5 mfp, less than the diffusion length (5.8 mfp): light leaves on every
  // side, no plane describes the boundary, and the bias must show (vrl_ms
  // measures +31 % there too).
  constexpr double kThickTolerance = 0.05;
  TempDir dir;
  const TableBias thick = OrdersAboveTwoOnTheSphere(20, false, dir.str());
  const TableBias thin = OrdersAboveTwoOnTheSphere(5, false, dir.str());
  EXPECT_LT(thick.RelativeError(), 0.02) << "too noisy to be a test";
  EXPECT_LT(std::abs(thick.RelativeBias()), kThickTolerance + 4 * thick.RelativeError());
  EXPECT_GT(thin.RelativeBias() - thick.RelativeBias(),
            4 * std::hypot(thin.RelativeError(), thick.RelativeError()));
}

// The camera-side estimator alone, on one point table in optical units.
class MsPointEstimator : public MsTableFixture<SourceType::kPoint> {
 protected:
  // A source 0.4 mfp off the camera ray, its photon arriving obliquely.
  const Vec3 p_{0.35, 0.2, 1.5}, w_ = Normalize(Vec3(-0.4, 0.1, 1.0)), o_{0, 0, 0}, d_{0, 0, 1};
  const double tmax_ = 6;
};

TEST_F(MsPointEstimator, IsUnbiasedWithRespectToTheTable) {
  // Reference: midpoint rule on 2e5 points (the integrand is bounded off the source).
  constexpr int kPoints = 200000;
  double reference = 0;
  const double dt = tmax_ / kPoints;
  for (int i = 0; i < kPoints; ++i) {
    const double t = (i + 0.5) * dt;
    reference += std::exp(-t) * table_->Lookup(p_, w_, 1.0, o_ + d_ * t, -d_) * dt;
  }
  ASSERT_GT(reference, 0);
  Rng rng(3, 0, 0);
  constexpr int kSamples = 40000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < kSamples; ++i) {
    const double v =
        EstimateMsPoint(Tables(1), p_, w_, RGB(1), o_, d_, tmax_, rng.Uniform(), rng.Uniform())[1];
    ASSERT_TRUE(std::isfinite(v) && v >= 0);
    sum += v;
    sum2 += v * v;
  }
  const double mean = sum / kSamples, se = std::sqrt((sum2 / kSamples - mean * mean) / (kSamples - 1));
  std::cout << "1D integral: estimator " << mean << " +- " << se << ", quadrature " << reference << "\n";
  EXPECT_LT(se, 0.01 * reference) << "too noisy to be a test";
  EXPECT_NEAR(mean, reference, 4 * se);
}

TEST_F(MsPointEstimator, FollowsTheSigmaTScalingLawAndIsLinearInPower) {
  // The same optical configuration at sigma_t = 0.5 and 2 (lengths / sigma_t):
  // S scales as sigma_t^3 (MsTable::Lookup), dt as 1 / sigma_t, so the
  // integral as sigma_t^2.
  Rng rng(4, 0, 0);
  for (int i = 0; i < 200; ++i) {
    const double u_pick = rng.Uniform(), u_t = rng.Uniform();
    const double unit = EstimateMsPoint(Tables(1), p_, w_, RGB(1), o_, d_, tmax_, u_pick, u_t)[0];
    for (double sigma : {0.5, 2.0}) {
      const double scaled =
          EstimateMsPoint(Tables(sigma), p_ / sigma, w_, RGB(1), o_, d_, tmax_ / sigma, u_pick, u_t)[0];
      EXPECT_NEAR(scaled, sigma * sigma * unit, 1e-9 * unit + 1e-300)
          << "sigma_t " << sigma << " sample " << i;
    }
    // Per channel: power (1, 2, 0.5); the per-channel path agrees with the shared one.
    MsMediumTables per_channel = Tables(1);
    per_channel.shared = false;
    const RGB c = EstimateMsPoint(per_channel, p_, w_, RGB(1, 2, 0.5), o_, d_, tmax_, u_pick, u_t);
    EXPECT_NEAR(c[0], unit, 1e-12 * unit);
    EXPECT_NEAR(c[1], 2 * unit, 1e-12 * unit);
    EXPECT_NEAR(c[2], 0.5 * unit, 1e-12 * unit);
  }
  // A channel without a table (it does not scatter) adds nothing.
  MsMediumTables missing = Tables(1);
  missing.shared = false;
  missing.table[2] = nullptr;
  EXPECT_EQ(EstimateMsPoint(missing, p_, w_, RGB(1), o_, d_, tmax_, 0.3, 0.4)[2], 0.0);
}

}  // namespace
}  // namespace haze::test
