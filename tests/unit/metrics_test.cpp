#include "jobs/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace haze {
namespace {

constexpr double kTol = 1e-12;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

ImageLayer Layer(int w, int h, std::vector<float> rgb) {
  ImageLayer l;
  l.name = "color";
  l.width = w;
  l.height = h;
  l.rgb = std::move(rgb);
  return l;
}

// Every channel of every pixel equal to v.
ImageLayer Uniform(int w, int h, float v) { return Layer(w, h, std::vector<float>(size_t(3 * w * h), v)); }

// A grey image (r = g = b) from per-pixel values, so luminance equals the value.
ImageLayer Grey(int w, int h, const std::vector<float>& v) {
  std::vector<float> rgb;
  for (float x : v) rgb.insert(rgb.end(), {x, x, x});
  return Layer(w, h, rgb);
}

// --- ComputeMetrics ----------------------------------------------------------------------------------

TEST(Metrics, HandComputedValues2x1) {
  // Differences (1, 0, -1), (0, 1, 2); the channel with a = b = 0 exercises the smape 0/0 rule.
  const ImageLayer a = Layer(2, 1, {2, 1, 0, 0, 3, 4});
  const ImageLayer b = Layer(2, 1, {1, 1, 1, 0, 2, 2});
  const LayerMetrics m = ComputeMetrics(a, b, {});
  EXPECT_EQ(m.pixels, 2);
  EXPECT_EQ(m.nan_fraction, 0.0);
  EXPECT_NEAR(m.mse, 7.0 / 6.0, kTol);
  EXPECT_NEAR(m.rel_mse, (1 / 1.01 + 1 / 1.01 + 1 / 4.01 + 4 / 4.01) / 6, kTol);
  EXPECT_NEAR(m.mape, (1 / 1.01 + 1 / 1.01 + 1 / 2.01 + 2 / 2.01) / 6, kTol);
  EXPECT_NEAR(m.smape, (2.0 / 3 + 2.0 / 1 + 2.0 / 5 + 4.0 / 6) / 6, kTol);
  EXPECT_NEAR(m.bias, 10.0 / 6 - 7.0 / 6, kTol);
  EXPECT_NEAR(m.rel_bias, 0.5 / (7.0 / 6), kTol);
  // d = (0, 1): med 0.5, sigma = 1.4826 * 0.5, so the threshold 7.91 is far above both.
  EXPECT_EQ(m.fireflies, 0);
}

TEST(Metrics, EpsilonOptionChangesDenominators) {
  const ImageLayer a = Layer(1, 1, {3, 1, 1});
  const ImageLayer b = Layer(1, 1, {2, 1, 0});
  MetricOptions o;
  o.epsilon = 0.5;
  const LayerMetrics m = ComputeMetrics(a, b, {}, o);
  EXPECT_NEAR(m.rel_mse, (1 / 4.5 + 0 + 1 / 0.5) / 3, kTol);
  EXPECT_NEAR(m.mape, (1 / 2.5 + 0 + 1 / 0.5) / 3, kTol);
  EXPECT_NEAR(m.smape, (2.0 / 5 + 0 + 2.0 / 1) / 3, kTol);
}

TEST(Metrics, MaskSelectsPixels) {
  // Pixels 1 and 3 are wildly wrong but masked out; any nonzero mask byte means "included".
  const ImageLayer a = Layer(2, 2, {3, 3, 3, 100, 100, 100, 1, 2, 3, -50, 0, 0});
  const ImageLayer b = Uniform(2, 2, 1);
  const LayerMetrics m = ComputeMetrics(a, b, {1, 0, 7, 0});
  EXPECT_EQ(m.pixels, 2);
  EXPECT_NEAR(m.mse, (4 + 4 + 4 + 0 + 1 + 4) / 6.0, kTol);
  EXPECT_NEAR(m.rel_mse, 17 / 1.01 / 6, kTol);
  EXPECT_NEAR(m.mape, 9 / 1.01 / 6, kTol);
  EXPECT_NEAR(m.smape, (3 * (4.0 / 4) + 0 + 2.0 / 3 + 4.0 / 4) / 6, kTol);
  EXPECT_NEAR(m.bias, 1.5, kTol);
  EXPECT_NEAR(m.rel_bias, 1.5, kTol);

  const LayerMetrics all = ComputeMetrics(a, b, {});
  EXPECT_EQ(all.pixels, 4);
  EXPECT_GT(all.mse, 1000.0);
}

TEST(Metrics, NanAndInfPixelsExcludedAndCounted) {
  // Pixel 1 has a NaN and pixel 2 an Inf in a; pixel 3 has a NaN in the reference only.
  const ImageLayer a = Layer(2, 2, {2, 2, 2, kNaN, 1, 1, 1, kInf, 1, 5, 5, 5});
  const ImageLayer b = Layer(2, 2, {1, 1, 1, 1, 1, 1, 1, 1, 1, kNaN, 1, 1});
  const LayerMetrics m = ComputeMetrics(a, b, {});
  EXPECT_EQ(m.nan_fraction, 0.5);  // 2 of 4; the broken reference pixel is not a's fault
  EXPECT_EQ(m.pixels, 1);          // only pixel 0 is left
  EXPECT_NEAR(m.mse, 1.0, kTol);
  EXPECT_NEAR(m.rel_mse, 1 / 1.01, kTol);
  EXPECT_NEAR(m.smape, 2.0 / 3, kTol);
  EXPECT_NEAR(m.bias, 1.0, kTol);
  EXPECT_NEAR(m.rel_bias, 1.0, kTol);
  EXPECT_TRUE(std::isfinite(m.mape));

  // The fraction is over masked-in pixels only.
  const LayerMetrics masked = ComputeMetrics(a, b, {1, 0, 1, 1});
  EXPECT_NEAR(masked.nan_fraction, 1.0 / 3, kTol);
  EXPECT_EQ(masked.pixels, 1);
  const LayerMetrics only_bad = ComputeMetrics(a, b, {0, 1, 1, 1});
  EXPECT_NEAR(only_bad.nan_fraction, 2.0 / 3, kTol);
  EXPECT_EQ(only_bad.pixels, 0);
  EXPECT_EQ(only_bad.mse, 0.0);
  EXPECT_EQ(only_bad.bias, 0.0);
}

TEST(Metrics, SmapeZeroOverZeroCountsAsZero) {
  const ImageLayer zero = Uniform(2, 2, 0);
  MetricOptions o;
  o.epsilon = 0;  // even without epsilon, a == b == 0 must not give NaN anywhere
  const LayerMetrics m = ComputeMetrics(zero, zero, {}, o);
  EXPECT_EQ(m.pixels, 4);
  EXPECT_EQ(m.smape, 0.0);
  EXPECT_EQ(m.mape, 0.0);
  EXPECT_EQ(m.rel_mse, 0.0);
  EXPECT_EQ(m.rel_bias, 0.0);
  EXPECT_EQ(m.fireflies, 0);

  // One nonzero channel among zeros: smape term 2|a|/|a| = 2, the five 0/0 terms count 0.
  const ImageLayer a = Layer(2, 1, {0, 0, 0, 0, 0, 0.5f});
  EXPECT_NEAR(ComputeMetrics(a, Uniform(2, 1, 0), {}).smape, 2.0 / 6, kTol);
}

TEST(Metrics, RelBiasZeroWhenReferenceMeanZero) {
  const LayerMetrics m = ComputeMetrics(Uniform(1, 1, 1), Uniform(1, 1, 0), {});
  EXPECT_NEAR(m.bias, 1.0, kTol);
  EXPECT_EQ(m.rel_bias, 0.0);
  EXPECT_NEAR(m.rel_mse, 1 / 0.01, 1e-9);
  EXPECT_NEAR(m.mape, 1 / 0.01, 1e-9);
  EXPECT_NEAR(m.smape, 2.0, kTol);
}

TEST(Metrics, NoConsideredPixelsGivesZeros) {
  const ImageLayer a = Uniform(2, 1, 3), b = Uniform(2, 1, 1);
  const LayerMetrics m = ComputeMetrics(a, b, {0, 0});
  EXPECT_EQ(m.pixels, 0);
  EXPECT_EQ(m.nan_fraction, 0.0);
  EXPECT_EQ(m.mse, 0.0);
  EXPECT_EQ(m.rel_mse, 0.0);
  EXPECT_EQ(m.smape, 0.0);
  EXPECT_EQ(m.mape, 0.0);
  EXPECT_EQ(m.bias, 0.0);
  EXPECT_EQ(m.rel_bias, 0.0);
  EXPECT_EQ(m.fireflies, 0);
  EXPECT_EQ(ComputeMetrics(Uniform(0, 0, 0), Uniform(0, 0, 0), {}).pixels, 0);
}

TEST(Metrics, SizeAndMaskMismatchThrow) {
  const ImageLayer a = Uniform(2, 1, 1), b = Uniform(2, 2, 1);
  try {
    ComputeMetrics(a, b, {});
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("2x1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("2x2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ComputeMetrics(b, b, {1, 1, 1}), std::invalid_argument);
  EXPECT_THROW(ComputeMetrics(b, b, {1, 1, 1, 1, 1}), std::invalid_argument);
  ImageLayer short_rgb = b;
  short_rgb.rgb.pop_back();
  EXPECT_THROW(ComputeMetrics(short_rgb, b, {}), std::invalid_argument);
  MetricOptions bad;
  bad.epsilon = -1;
  EXPECT_THROW(ComputeMetrics(b, b, {}, bad), std::invalid_argument);
}

TEST(Metrics, CompareLayersAgreesWithComputeMetrics) {
  const ImageLayer a = Layer(2, 1, {2, 1, 0, 0, 3, 4});
  const ImageLayer b = Layer(2, 1, {1, 1, 1, 0, 2, 2});
  const ImageDiff d = CompareLayers(a, b);
  const LayerMetrics m = ComputeMetrics(a, b, {});
  EXPECT_EQ(d.pixels, 2);
  EXPECT_NEAR(d.mse, m.mse, kTol);
  EXPECT_NEAR(d.rel_mse, m.rel_mse, kTol);
  EXPECT_NEAR(d.mean_a - d.mean_b, m.bias, kTol);
  EXPECT_THROW(CompareLayers(a, Uniform(1, 2, 1)), std::invalid_argument);
}

// --- Fireflies -----------------------------------------------------------------------------------

TEST(Metrics, FireflySpikeAmongNoise) {
  // Reference 0.25; d = a - b per pixel. Sorted d: -0.2 -0.15 -0.1 -0.05 0.05 0.1 0.2 0.3 20, so
  // med = 0.05, |d - med| has median 0.15, sigma = 0.22239 and the k = 10 threshold is 2.2739.
  // Both 0.3 and 20 exceed L(b) = 0.25, but only the spike clears the threshold.
  const std::vector<float> d = {0.3f, -0.2f, 0.1f, -0.1f, 0.2f, -0.15f, 0.05f, -0.05f, 20};
  std::vector<float> av;
  for (float x : d) av.push_back(0.25f + x);
  const ImageLayer a = Grey(3, 3, av), b = Uniform(3, 3, 0.25f);
  EXPECT_EQ(ComputeMetrics(a, b, {}).fireflies, 1);
  // k = 0 leaves only "above the median and double the reference": 0.3 and 20.
  MetricOptions o;
  o.firefly_k = 0;
  EXPECT_EQ(ComputeMetrics(a, b, {}, o).fireflies, 2);
  // Masking the spike out leaves none.
  EXPECT_EQ(ComputeMetrics(a, b, {1, 1, 1, 1, 1, 1, 1, 1, 0}).fireflies, 0);
}

TEST(Metrics, FireflyNeedsDoubleTheReference) {
  // A converged image: sigma = 0, so any d > 0 clears the sigma test; the doubling rule decides.
  std::vector<float> v(9, 1.0f);
  v[4] = 1.5f;  // 50% too bright: not a firefly
  EXPECT_EQ(ComputeMetrics(Grey(3, 3, v), Uniform(3, 3, 1), {}).fireflies, 0);
  v[4] = 2.5f;  // more than double: a firefly
  EXPECT_EQ(ComputeMetrics(Grey(3, 3, v), Uniform(3, 3, 1), {}).fireflies, 1);
}

TEST(Metrics, FireflyEvenCountMedian) {
  // d = {0, 1, 1.25, 3} over reference 0.25: med = (1 + 1.25) / 2 = 1.125. With k = 0 the pixels
  // above it are 1.25 and 3. With k = 1: |d - med| = {1.125, 0.125, 0.125, 1.875}, median 0.625,
  // threshold 1.125 + 1.4826 * 0.625 = 2.0516, so only 3 remains.
  const ImageLayer a = Grey(2, 2, {0.25f, 1.25f, 1.5f, 3.25f}), b = Uniform(2, 2, 0.25f);
  MetricOptions o;
  o.firefly_k = 0;
  EXPECT_EQ(ComputeMetrics(a, b, {}, o).fireflies, 2);
  o.firefly_k = 1;
  EXPECT_EQ(ComputeMetrics(a, b, {}, o).fireflies, 1);
}

TEST(Metrics, FireflyPerfectImageHasNone) {
  const ImageLayer b = Grey(3, 3, {0, 0.5f, 1, 2, 4, 8, 16, 0, 100});
  const LayerMetrics m = ComputeMetrics(b, b, {});
  EXPECT_EQ(m.fireflies, 0);
  EXPECT_EQ(m.mse, 0.0);
  EXPECT_EQ(m.smape, 0.0);
}

// --- Seed statistics -------------------------------------------------------------------------------

TEST(Metrics, SeedStatisticsKnownBiasAndVariance) {
  // Pixel 0: reference 1, seeds 1 + {0.125, 0.375, 0.25, 0.5}: mean offset 0.3125, sample variance
  // 0.078125 / 3. Pixel 1: reference 2, all seeds exact (no bias, no variance).
  const float deltas[4] = {0.125f, 0.375f, 0.25f, 0.5f};
  std::vector<ImageLayer> seeds;
  for (float dl : deltas) seeds.push_back(Grey(2, 1, {1 + dl, 2}));
  std::vector<const ImageLayer*> ptrs;
  for (const auto& s : seeds) ptrs.push_back(&s);
  const ImageLayer b = Grey(2, 1, {1, 2});
  const SeedStatistics s = ComputeSeedStatistics(ptrs, b, {});
  EXPECT_EQ(s.seeds, 4);
  EXPECT_EQ(s.pixels, 2);
  const double s2 = 0.078125 / 3;
  // Three of the six values carry pixel 0's statistics, weight 1 / (1 + 0.01).
  EXPECT_NEAR(s.variance, 3 * (s2 / 1.01) / 6, kTol);
  EXPECT_NEAR(s.bias2, 3 * ((0.3125 * 0.3125 - s2 / 4) / 1.01) / 6, kTol);
  EXPECT_NEAR(s.rel_mse, 3 * (0.1171875 / 1.01) / 6, kTol);  // mean of delta^2 = 0.46875 / 4
  EXPECT_NEAR(s.rel_mse, s.bias2 + s.variance, kTol);

  // Agrees with the per-image metric.
  double mean_rel_mse = 0;
  for (const auto* img : ptrs) mean_rel_mse += ComputeMetrics(*img, b, {}).rel_mse / 4;
  EXPECT_NEAR(s.rel_mse, mean_rel_mse, kTol);
}

TEST(Metrics, SeedStatisticsUnbiasedEstimateCanBeNegative) {
  // Seeds symmetric about the reference: (m - b)^2 = 0, s^2 = 0.125, so bias2 = -s^2/2 / 1.01.
  const ImageLayer lo = Uniform(1, 1, 0.75f), hi = Uniform(1, 1, 1.25f), b = Uniform(1, 1, 1);
  const SeedStatistics s = ComputeSeedStatistics({&lo, &hi}, b, {});
  EXPECT_NEAR(s.variance, 0.125 / 1.01, kTol);
  EXPECT_NEAR(s.bias2, -0.0625 / 1.01, kTol);
  EXPECT_NEAR(s.rel_mse, 0.0625 / 1.01, kTol);
}

TEST(Metrics, SeedStatisticsSkipsNonFiniteAndMask) {
  // Pixel 0: seeds 2 and 4 on reference 3 (unbiased, s^2 = 2). Pixel 1 is NaN in one seed.
  const ImageLayer a1 = Grey(2, 1, {2, 1}), a2 = Grey(2, 1, {4, kNaN}), b = Uniform(2, 1, 3);
  const SeedStatistics s = ComputeSeedStatistics({&a1, &a2}, b, {});
  EXPECT_EQ(s.pixels, 1);
  EXPECT_NEAR(s.variance, 2 / 9.01, kTol);
  EXPECT_NEAR(s.bias2, -1 / 9.01, kTol);
  EXPECT_NEAR(s.rel_mse, 1 / 9.01, kTol);
  const SeedStatistics none = ComputeSeedStatistics({&a1, &a2}, b, {0, 1});
  EXPECT_EQ(none.pixels, 0);
  EXPECT_EQ(none.variance, 0.0);
  EXPECT_EQ(none.bias2, 0.0);
  EXPECT_EQ(none.rel_mse, 0.0);
}

TEST(Metrics, SeedStatisticsRejectsBadInput) {
  const ImageLayer a = Uniform(2, 1, 1), b = Uniform(2, 1, 1), wrong = Uniform(1, 2, 1);
  EXPECT_THROW(ComputeSeedStatistics({&a}, b, {}), std::invalid_argument);
  EXPECT_THROW(ComputeSeedStatistics({}, b, {}), std::invalid_argument);
  EXPECT_THROW(ComputeSeedStatistics({&a, nullptr}, b, {}), std::invalid_argument);
  EXPECT_THROW(ComputeSeedStatistics({&a, &wrong}, b, {}), std::invalid_argument);
  EXPECT_THROW(ComputeSeedStatistics({&a, &a}, b, {1}), std::invalid_argument);
}

// --- TimeToError -------------------------------------------------------------------------------------

TEST(Metrics, TimeToErrorLogLogInterpolation) {
  // log10 err falls 0 -> -2 while log10 t rises 0 -> 1; -1 is halfway: t = 10^0.5.
  auto t = TimeToError({{1, 1}, {10, 0.01}}, 0.1);
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR(*t, std::sqrt(10.0), kTol);
  // log2: err -1 -> -3, t 1 -> 3; threshold -2 is halfway: t = 4.
  t = TimeToError({{2, 0.5}, {8, 0.125}}, 0.25);
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR(*t, 4.0, kTol);
  // The first crossing counts, not a later one after the error rose again: log2 t = 1.
  t = TimeToError({{1, 1}, {4, 0.0625}, {8, 0.5}, {16, 0.01}}, 0.25);
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR(*t, 2.0, kTol);
  // Landing exactly on the threshold gives that point's time.
  t = TimeToError({{1, 1}, {2, 0.1}, {4, 0.01}}, 0.1);
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR(*t, 2.0, kTol);
}

TEST(Metrics, TimeToErrorFirstPointBelow) {
  const auto t = TimeToError({{5, 0.05}, {10, 0.01}}, 0.1);
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(*t, 5.0);
}

TEST(Metrics, TimeToErrorNeverReached) {
  EXPECT_FALSE(TimeToError({{1, 1}, {2, 0.5}, {4, 0.2}}, 0.1).has_value());
  EXPECT_FALSE(TimeToError({}, 0.1).has_value());
  EXPECT_FALSE(TimeToError({{1, std::nan("")}, {2, std::nan("")}}, 0.1).has_value());
}

TEST(Metrics, TimeToErrorDegenerateCurves) {
  // An exact zero error counts as reached; no log line through it, so its own time.
  auto t = TimeToError({{1, 1}, {3, 0}}, 0.1);
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(*t, 3.0);
  // A point at t = 0 cannot be placed on a log axis: the time of the point at/below.
  t = TimeToError({{0, 1}, {2, 0.01}}, 0.1);
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(*t, 2.0);
  // Infinite error above the threshold (a diverged first pass).
  t = TimeToError({{1, std::numeric_limits<double>::infinity()}, {2, 0.01}}, 0.1);
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(*t, 2.0);
  EXPECT_THROW(TimeToError({{2, 1}, {1, 0.01}}, 0.1), std::invalid_argument);
}

// --- RelativeErrorMap ----------------------------------------------------------------------------------

TEST(Metrics, ErrorMapColours) {
  // Reference 1, epsilon 0 so e is exact: top row e = 0 and NaN, bottom row e = 0.5 and 1.
  MetricOptions o;
  o.epsilon = 0;
  const ImageLayer b = Uniform(2, 2, 1);
  const ImageLayer a = Layer(2, 2, {1, 1, 1, kNaN, 1, 1, 1.5f, 1.5f, 1.5f, 2, 2, 2});
  const std::vector<uint8_t> map = RelativeErrorMap(a, b, 1.0, o);
  const std::vector<uint8_t> expected = {70, 0, 85, 255, 0, 255, 35, 145, 140, 250, 230, 40};
  EXPECT_EQ(map, expected);

  // Above max clamps to the top colour; e = 1/8 is halfway between the first two anchors.
  const ImageLayer c = Layer(2, 1, {1.125f, 1.125f, 1.125f, 50, 50, 50});
  const std::vector<uint8_t> expected_c = {65, 40, 113, 250, 230, 40};
  EXPECT_EQ(RelativeErrorMap(c, Uniform(2, 1, 1), 1.0, o), expected_c);

  // Default epsilon, e = 0 is the bottom colour; Inf in a and a non-finite reference are magenta.
  const ImageLayer d = Layer(3, 1, {2, 2, 2, 1, kInf, 1, 1, 1, 1});
  const ImageLayer db = Layer(3, 1, {2, 2, 2, 1, 1, 1, kNaN, 1, 1});
  const std::vector<uint8_t> expected_d = {70, 0, 85, 255, 0, 255, 255, 0, 255};
  EXPECT_EQ(RelativeErrorMap(d, db, 0.5), expected_d);
}

TEST(Metrics, ErrorMapRejectsBadInput) {
  const ImageLayer a = Uniform(2, 1, 1);
  EXPECT_THROW(RelativeErrorMap(a, Uniform(1, 1, 1), 1.0), std::invalid_argument);
  EXPECT_THROW(RelativeErrorMap(a, a, 0.0), std::invalid_argument);
  EXPECT_THROW(RelativeErrorMap(a, a, std::nan("")), std::invalid_argument);
}

}  // namespace
}  // namespace haze
