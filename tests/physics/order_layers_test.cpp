// Per-order layers: they add up to color, and a render restricted with
// min_order/max_order matches the same layers of a full render (statistically,
// per pixel block, since restricted renders draw different random numbers).
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "tests/physics/render_helpers.h"

namespace haze::test {
namespace {

// A small scattering cube on a diffuse floor under an area light: every order contributes.
const char* kScene = R"({
  "description": "scattering cube for order-layer tests",
  "camera": {"eye": [0, 1.2, 3], "target": [0, 0.3, 0], "fov": 35, "resolution": [16, 16]},
  "media": [{"name": "milk", "sigma_a": [0.02, 0.05, 0.1], "sigma_s": [1.5, 2.0, 2.5], "g": 0.3}],
  "materials": [{"name": "boundary", "type": "null"}, {"name": "floor", "type": "diffuse", "reflectance": 0.6},
                {"name": "lamp", "type": "diffuse", "reflectance": 0}],
  "shapes": [
    {"type": "box", "min": [-0.5, 0, -0.5], "max": [0.5, 1, 0.5], "material": "boundary", "medium": "milk"},
    {"type": "rectangle", "center": [0, 0, 0], "u": [0, 0, 6], "v": [6, 0, 0], "material": "floor"},
    {"type": "rectangle", "center": [0, 2.5, 0], "u": [1, 0, 0], "v": [0, 0, 1], "material": "lamp",
     "emission": 8}
  ]
})";

TEST(OrderLayers, SumToColor) {
  const Rendered r = Render(kScene, "volpath", 16);
  const FilmLayout& layout = r.film.layout();
  for (int p = 0; p < layout.num_pixels(); ++p) {
    RGB sum;
    for (int l = 1; l < layout.num_layers(); ++l) sum += r.film.Mean(l, p);
    const RGB color = r.film.Mean(kColorLayer, p);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(sum[c], color[c], 1e-5 * (1 + color[c])) << "pixel " << p;
  }
}

TEST(OrderLayers, RestrictedRendersMatchLayers) {
  const Rendered full = Render(kScene, "volpath", 256, {}, 11);
  const FilmLayout& layout = full.film.layout();
  // Single scattering alone.
  const Rendered single = Render(kScene, "volpath", 256, {{"min_order", "1"}, {"max_order", "1"}}, 12);
  ExpectLayersAgree(single.film, kColorLayer, full.film, layout.OrderLayer(1), "order 1");
  // Only order >= 3 (what tables will replace).
  const Rendered high = Render(kScene, "volpath", 256, {{"min_order", "3"}}, 13);
  ExpectLayersAgree(high.film, kColorLayer, full.film, layout.OrderLayer(3), "orders 3+");
  // Restricted renders put nothing outside their range.
  EXPECT_EQ(ImageMean(single.film, layout.OrderLayer(0), 0).mean, 0.0);
  EXPECT_EQ(ImageMean(single.film, layout.OrderLayer(2), 0).mean, 0.0);
  EXPECT_EQ(ImageMean(high.film, layout.OrderLayer(2), 0).mean, 0.0);
  EXPECT_GT(ImageMean(high.film, layout.OrderLayer(3), 0).mean, 0.0);
}

// Same job, same image, for any thread count: bitwise.
TEST(Determinism, SameImageForOneAndTwoThreads) {
  const Rendered one = Render(kScene, "volpath", 6, {}, 5, 1);
  const Rendered two = Render(kScene, "volpath", 6, {}, 5, 2);
  const FilmLayout& layout = one.film.layout();
  for (int l = 0; l < layout.num_layers(); ++l)
    for (int p = 0; p < layout.num_pixels(); ++p) {
      ASSERT_EQ(one.film.Mean(l, p), two.film.Mean(l, p)) << "layer " << l << " pixel " << p;
      ASSERT_EQ(one.film.VarianceOfMean(l, p), two.film.VarianceOfMean(l, p));
    }
  // A different seed gives a different image (the comparison can fail).
  const Rendered other = Render(kScene, "volpath", 6, {}, 6, 2);
  bool differs = false;
  for (int p = 0; p < layout.num_pixels() && !differs; ++p)
    differs = !(other.film.Mean(kColorLayer, p) == one.film.Mean(kColorLayer, p));
  EXPECT_TRUE(differs);
}

}  // namespace
}  // namespace haze::test
