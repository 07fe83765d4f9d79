// Per-order layers: they add up to color, and a render restricted with
// min_order/max_order matches the same layers of a full render (statistically,
// per pixel block, since restricted renders draw different random numbers).
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "tests/physics/render_helpers.h"
#include "tests/physics/test_scenes.h"

namespace haze::test {
namespace {

TEST(OrderLayers, SumToColor) {
  const Rendered r = Render(kAreaLitCube, "volpath", 16);
  const FilmLayout& layout = r.film.layout();
  for (int p = 0; p < layout.num_pixels(); ++p) {
    RGB sum;
    // The extra layers overlap the others: not part of the sum.
    for (int l = 1; l < layout.num_layers() - layout.num_extra_layers(); ++l) sum += r.film.Mean(l, p);
    const RGB color = r.film.Mean(kColorLayer, p);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(sum[c], color[c], 1e-5 * (1 + color[c])) << "pixel " << p;
  }
}

TEST(OrderLayers, RestrictedRendersMatchLayers) {
  const Rendered full = Render(kAreaLitCube, "volpath", 256, {}, 11);
  const FilmLayout& layout = full.film.layout();
  // Single scattering alone.
  const Rendered single = Render(kAreaLitCube, "volpath", 256, {{"min_order", "1"}, {"max_order", "1"}}, 12);
  ExpectLayersAgree(single.film, kColorLayer, full.film, layout.OrderLayer(1), "order 1");
  // Only order >= 3 (what tables will replace).
  const Rendered high = Render(kAreaLitCube, "volpath", 256, {{"min_order", "3"}}, 13);
  ExpectLayersAgree(high.film, kColorLayer, full.film, layout.OrderLayer(3), "orders 3+");
  // Restricted renders put nothing outside their range.
  EXPECT_EQ(ImageMean(single.film, layout.OrderLayer(0), 0).mean, 0.0);
  EXPECT_EQ(ImageMean(single.film, layout.OrderLayer(2), 0).mean, 0.0);
  EXPECT_EQ(ImageMean(high.film, layout.OrderLayer(2), 0).mean, 0.0);
  EXPECT_GT(ImageMean(high.film, layout.OrderLayer(3), 0).mean, 0.0);
}

// Same job, same image, for any thread count: bitwise.
TEST(Determinism, SameImageForOneAndTwoThreads) {
  const Rendered one = Render(kAreaLitCube, "volpath", 6, {}, 5, 1);
  const Rendered two = Render(kAreaLitCube, "volpath", 6, {}, 5, 2);
  const FilmLayout& layout = one.film.layout();
  for (int l = 0; l < layout.num_layers(); ++l)
    for (int p = 0; p < layout.num_pixels(); ++p) {
      ASSERT_EQ(one.film.Mean(l, p), two.film.Mean(l, p)) << "layer " << l << " pixel " << p;
      ASSERT_EQ(one.film.VarianceOfMean(l, p), two.film.VarianceOfMean(l, p));
    }
  // A different seed gives a different image (the comparison can fail).
  const Rendered other = Render(kAreaLitCube, "volpath", 6, {}, 6, 2);
  bool differs = false;
  for (int p = 0; p < layout.num_pixels() && !differs; ++p)
    differs = !(other.film.Mean(kColorLayer, p) == one.film.Mean(kColorLayer, p));
  EXPECT_TRUE(differs);
}

}  // namespace
}  // namespace haze::test
