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

// Doubles over 80 binary orders of magnitude (squared: 160), both signs, some zeros.
std::vector<double> WideTerms(size_t n, uint32_t seed, bool squared = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> exponent(-40, 40), mantissa(1, 2);
  std::vector<double> terms(n);
  for (size_t i = 0; i < n; ++i) {
    const double sign = (rng() & 1) ? 1 : -1;
    const double x = std::ldexp(mantissa(rng), int(exponent(rng)));
    terms[i] = (rng() % 17 == 0) ? 0.0 : (squared ? x * x : sign * x);
  }
  return terms;
}

ExactSums SumOf(const std::vector<double>& terms) {
  ExactSums s(1);
  for (double x : terms) s.Add(0, x);
  return s;
}

TEST(ExactSums, AnyOrderAndGroupingGivesTheSameBits) {
  for (const bool squared : {false, true}) {
    std::vector<double> terms = WideTerms(5000, 7, squared);
    const ExactSums in_order = SumOf(terms);
    std::mt19937 rng(3);
    for (int trial = 0; trial < 20; ++trial) {
      std::shuffle(terms.begin(), terms.end(), rng);
      // Random groups, summed apart, merged in a random order.
      std::vector<size_t> cuts = {0, terms.size()};
      for (int c = 0; c < 1 + trial % 7; ++c) cuts.push_back(rng() % terms.size());
      std::sort(cuts.begin(), cuts.end());
      std::vector<ExactSums> groups;
      for (size_t g = 0; g + 1 < cuts.size(); ++g)
        groups.push_back(SumOf({terms.begin() + long(cuts[g]), terms.begin() + long(cuts[g + 1])}));
      std::shuffle(groups.begin(), groups.end(), rng);
      ExactSums merged(1);
      for (const ExactSums& g : groups) merged.Merge(g);
      EXPECT_TRUE(merged == in_order) << "trial " << trial;
      EXPECT_EQ(merged.Value(0), in_order.Value(0));
    }
  }
}

TEST(ExactSums, ValueIsTheExactSumWhereADoubleHoldsIt) {
  // Multiples of 2^-20 below 2^20: every partial sum is exact in a double.
  std::mt19937 rng(11);
  std::vector<double> terms(20000);
  double exact = 0;
  for (double& x : terms) {
    x = std::ldexp(double(int(rng() % 2000001) - 1000000), -20);
    exact += x;
  }
  EXPECT_EQ(SumOf(terms).Value(0), exact);
}

TEST(ExactSums, WideRangeSumsAreAsAccurateAsALongDoubleSum) {
  // Positive terms over 160 binary orders: a long double (64-bit) sum, large
  // terms first, is within a few of its ulps of the truth; the exact sum rounds once.
  std::vector<double> terms = WideTerms(3000, 5, true);
  std::sort(terms.begin(), terms.end(), [](double a, double b) { return a > b; });
  long double reference = 0;
  for (double x : terms) reference += x;
  EXPECT_NEAR(SumOf(terms).Value(0) / double(reference), 1.0, 1e-15);
}

TEST(ExactSums, TermsFarBelowTheLargestAreDroppedWhateverTheOrder) {
  // 2^100 and 1: the window (96 bits) cannot hold both; 1 is dropped whether
  // it came first or last, and a later merge of small terms is dropped too.
  ExactSums a(1), b(1);
  a.Add(0, 1.0);
  a.Add(0, std::ldexp(1.0, 100));
  b.Add(0, std::ldexp(1.0, 100));
  b.Add(0, 1.0);
  EXPECT_TRUE(a == b);
  EXPECT_EQ(a.Value(0), std::ldexp(1.0, 100));
  ExactSums small(1);
  small.Add(0, 3.0);
  a.Merge(small);
  EXPECT_TRUE(a == b);
  // Bits 2^-62 below the largest term are kept: 1 + 2^-52 next to 2^10.
  ExactSums c(1);
  c.Add(0, std::ldexp(1.0, 10));
  c.Add(0, 1.0 + std::ldexp(1.0, -52));
  c.Add(0, -std::ldexp(1.0, 10));
  EXPECT_EQ(c.Value(0), 1.0 + std::ldexp(1.0, -52));
  // ValueWithTerm reads as if the term were added, and changes nothing.
  const ExactSums before = c;
  EXPECT_EQ(c.ValueWithTerm(0, 2.0), 3.0 + std::ldexp(1.0, -52));
  EXPECT_TRUE(c == before);
}

TEST(ExactSums, CancellingTermsLeaveZero) {
  ExactSums s(1);
  for (double x : {1e10, 3.25, -1e10, -3.25}) s.Add(0, x);
  EXPECT_EQ(s.Value(0), 0.0);
}

TEST(ExactSums, RestoreRoundTripsAndRefusesABrokenState) {
  ExactSums s(4);
  s.Add(1, 2.5);
  s.Add(3, 1e-300);
  ExactSums t(4);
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
  // Block 1: any cuts. Block 4: cuts on block boundaries (shard_plan.h), the
  // last range ending mid-block as a job's last pass does.
  for (const auto& [block, cut_sets] : std::vector<std::pair<int, std::vector<std::vector<int>>>>{
           {1, {{0, 40}, {0, 13, 40}, {0, 1, 2, 39, 40}}}, {4, {{0, 38}, {0, 12, 38}, {0, 4, 8, 36, 38}}}}) {
    const int total = cut_sets[0].back();
    Film whole(layout, block);
    for (int p = 0; p < total; ++p) whole.AddPass(passes[size_t(p)], p);
    for (const std::vector<int>& cuts : cut_sets) {
      Film merged(layout);
      for (size_t s = cuts.size() - 1; s-- > 0;) {  // shards merged last first
        Film shard(layout, block);
        for (int p = cuts[s]; p < cuts[s + 1]; ++p) shard.AddPass(passes[size_t(p)], p);
        merged.Merge(shard);
      }
      EXPECT_TRUE(merged.SameState(whole)) << "block " << block;
      const auto a = merged.ToImageLayers(), b = whole.ToImageLayers();
      for (size_t l = 0; l < a.size(); ++l) EXPECT_EQ(a[l].rgb, b[l].rgb) << a[l].name << " block " << block;
    }
  }
}

}  // namespace
}  // namespace haze
