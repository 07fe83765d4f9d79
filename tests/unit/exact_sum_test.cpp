// Exact sums: the same bits for any order and grouping of the terms, and the
// value of the true sum to (at least) double precision.
#include "engine/film/exact_sum.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "engine/film/film.h"

namespace haze {
namespace {

// Floats over 80 binary orders of magnitude, both signs, some zeros.
std::vector<float> WideTerms(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> exponent(-40, 40), mantissa(1, 2);
  std::vector<float> terms(n);
  for (size_t i = 0; i < n; ++i) {
    const double sign = (rng() & 1) ? 1 : -1;
    terms[i] = (rng() % 17 == 0) ? 0.0f : float(sign * std::ldexp(mantissa(rng), int(exponent(rng))));
  }
  return terms;
}

ExactSums SumOf(const std::vector<float>& terms, ExactSums::Of of) {
  ExactSums s(1, of);
  for (float x : terms) s.Add(0, x);
  return s;
}

TEST(ExactSums, AnyOrderAndGroupingGivesTheSameBits) {
  for (const auto of : {ExactSums::Of::kValues, ExactSums::Of::kSquares}) {
    std::vector<float> terms = WideTerms(5000, 7);
    const ExactSums in_order = SumOf(terms, of);
    std::mt19937 rng(3);
    for (int trial = 0; trial < 20; ++trial) {
      std::shuffle(terms.begin(), terms.end(), rng);
      // Random groups, summed apart, merged in a random order.
      std::vector<size_t> cuts = {0, terms.size()};
      for (int c = 0; c < 1 + trial % 7; ++c) cuts.push_back(rng() % terms.size());
      std::sort(cuts.begin(), cuts.end());
      std::vector<ExactSums> groups;
      for (size_t g = 0; g + 1 < cuts.size(); ++g)
        groups.push_back(SumOf({terms.begin() + long(cuts[g]), terms.begin() + long(cuts[g + 1])}, of));
      std::shuffle(groups.begin(), groups.end(), rng);
      ExactSums merged(1, of);
      for (const ExactSums& g : groups) merged.Merge(g);
      EXPECT_TRUE(merged == in_order) << "trial " << trial;
      EXPECT_EQ(merged.Value(0), in_order.Value(0));
    }
  }
}

TEST(ExactSums, ValueIsTheExactSumWhereADoubleHoldsIt) {
  // Multiples of 2^-20 below 2^20: every partial sum is exact in a double.
  std::mt19937 rng(11);
  std::vector<float> terms(20000);
  double exact = 0, exact_sq = 0;
  for (float& x : terms) {
    x = std::ldexp(float(int(rng() % 2000001) - 1000000), -20);
    exact += double(x);
  }
  ExactSums sums = SumOf(terms, ExactSums::Of::kValues);
  EXPECT_EQ(sums.Value(0), exact);
  // Squares: multiples of 2^-20 below 1, squares multiples of 2^-40 below 1.
  for (float& x : terms) {
    x = std::ldexp(float(rng() % (1u << 20)), -20);
    exact_sq += double(x) * double(x);
  }
  EXPECT_EQ(SumOf(terms, ExactSums::Of::kSquares).Value(0), exact_sq);
}

TEST(ExactSums, WideRangeSumsAreAsAccurateAsALongDoubleSum) {
  // Positive terms over 80 orders: a long double (64-bit) sum, large terms
  // first, is within a few of its ulps of the truth; the exact sum rounds once.
  for (const auto of : {ExactSums::Of::kValues, ExactSums::Of::kSquares}) {
    std::vector<float> terms = WideTerms(3000, 5);
    for (float& x : terms) x = std::fabs(x);
    std::sort(terms.begin(), terms.end(), [](float a, float b) { return a > b; });
    long double reference = 0;
    for (float x : terms) reference += of == ExactSums::Of::kValues ? (long double)x : (long double)x * x;
    const double value = SumOf(terms, of).Value(0);
    EXPECT_NEAR(value / double(reference), 1.0, 1e-15);
  }
}

TEST(ExactSums, TermsFarBelowTheLargestAreDroppedWhateverTheOrder) {
  // 2^100 and 1: the window (96 bits) cannot hold both; 1 is dropped whether
  // it came first or last, and a later merge of small terms is dropped too.
  ExactSums a(1, ExactSums::Of::kValues), b(1, ExactSums::Of::kValues);
  a.Add(0, 1.0f);
  a.Add(0, std::ldexp(1.0f, 100));
  b.Add(0, std::ldexp(1.0f, 100));
  b.Add(0, 1.0f);
  EXPECT_TRUE(a == b);
  EXPECT_EQ(a.Value(0), std::ldexp(1.0, 100));
  ExactSums small(1, ExactSums::Of::kValues);
  small.Add(0, 3.0f);
  a.Merge(small);
  EXPECT_TRUE(a == b);
  // Within 2^60 of the largest term, nothing is lost.
  ExactSums c(1, ExactSums::Of::kValues);
  c.Add(0, std::ldexp(1.0f, 60));
  c.Add(0, 1.0f);
  EXPECT_EQ(c.Value(0), std::ldexp(1.0, 60) + 1.0);
}

TEST(ExactSums, CancellingTermsLeaveZero) {
  ExactSums s(1, ExactSums::Of::kValues);
  for (float x : {1e10f, 3.25f, -1e10f, -3.25f}) s.Add(0, x);
  EXPECT_EQ(s.Value(0), 0.0);
}

TEST(ExactSums, RestoreRoundTripsAndRefusesABrokenState) {
  ExactSums s(4, ExactSums::Of::kSquares);
  s.Add(1, 2.5f);
  s.Add(3, 1e-30f);
  ExactSums t(4, ExactSums::Of::kSquares);
  t.Restore(s.tops(), s.bins());
  EXPECT_TRUE(t == s);
  EXPECT_THROW(t.Restore(s.tops(), {1, 2, 3}), std::invalid_argument);
  std::vector<int32_t> off_grid = s.tops();
  off_grid[1] = 1000;
  EXPECT_THROW(t.Restore(off_grid, s.bins()), std::invalid_argument);
  std::vector<int64_t> stray = s.bins();
  stray[0] = 5;  // accumulator 0 is empty
  EXPECT_THROW(t.Restore(s.tops(), stray), std::invalid_argument);
}

TEST(ExactSums, FilmsMergedFromPassRangesEqualTheFilmOfAllPasses) {
  const FilmLayout layout(3, 2, 2, true);
  std::mt19937 rng(1);
  std::lognormal_distribution<double> value(0, 4);  // heavy tails, like fireflies
  std::vector<PassImage> passes;
  for (int p = 0; p < 40; ++p) {
    PassImage pass(layout);
    for (int px = 0; px < layout.num_pixels(); ++px) {
      pass.AddContribution(px, int(rng() % 4), RGB(value(rng), value(rng), 0));
      if (rng() % 3 == 0) pass.AddTableContribution(px, RGB(value(rng)));
    }
    passes.push_back(std::move(pass));
  }
  Film whole(layout);
  for (const PassImage& p : passes) whole.AddPass(p);
  for (const std::vector<int>& cuts : std::vector<std::vector<int>>{{0, 40}, {0, 13, 40}, {0, 1, 2, 39, 40}}) {
    Film merged(layout);
    for (size_t s = cuts.size() - 1; s-- > 0;) {  // shards merged last first
      Film shard(layout);
      for (int p = cuts[s]; p < cuts[s + 1]; ++p) shard.AddPass(passes[size_t(p)]);
      merged.Merge(shard);
    }
    EXPECT_TRUE(merged.SameState(whole));
    const auto a = merged.ToImageLayers(), b = whole.ToImageLayers();
    for (size_t l = 0; l < a.size(); ++l) EXPECT_EQ(a[l].rgb, b[l].rgb) << a[l].name;
  }
}

}  // namespace
}  // namespace haze
