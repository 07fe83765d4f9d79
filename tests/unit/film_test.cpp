// The film's accounting of what it leaves out: NaN and infinite
// contributions are counted per pass and per film, never added.
#include "engine/film/film.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace haze {
namespace {

TEST(Film, DiscardsAndCountsNonFiniteContributions) {
  const FilmLayout layout(2, 2, 3);
  PassImage pass(layout);
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  pass.AddContribution(0, 1, RGB(1, 2, 3));
  pass.AddContribution(0, 1, RGB(nan, 0, 0));
  pass.AddContribution(3, 2, RGB(0, inf, 0));
  pass.AddContribution(3, 2, RGB(0.5));
  EXPECT_EQ(pass.Discarded(), 2);
  Film film(layout);
  film.AddPass(pass);
  EXPECT_EQ(film.discarded(), 2);
  EXPECT_EQ(film.Mean(kColorLayer, 0), RGB(1, 2, 3));
  EXPECT_EQ(film.Mean(layout.OrderLayer(2), 3), RGB(0.5));
  pass.Clear();
  EXPECT_EQ(pass.Discarded(), 0);
  film.AddPass(pass);
  Film other(layout);
  other.AddPass(pass);
  other.Merge(film);
  EXPECT_EQ(other.discarded(), 2);
  EXPECT_EQ(other.passes(), 3);
}

}  // namespace
}  // namespace haze
