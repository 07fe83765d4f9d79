// lighttrace against volpath on scenes both can render, per pixel block and
// per scattering-order layer; light-emission sampling of every light type;
// determinism of the splat accumulation.
#include <string>

#include <gtest/gtest.h>

#include "tests/physics/render_helpers.h"
#include "tests/physics/test_scenes.h"

namespace haze::test {
namespace {

void ExpectAllLayersAgree(const Rendered& a, const Rendered& b, const std::string& what) {
  const FilmLayout& layout = a.film.layout();
  for (int l = 0; l < layout.num_layers(); ++l)
    ExpectLayersAgree(a.film, l, b.film, l, what + " " + layout.LayerName(l));
}

TEST(LightTrace, AgreesWithVolPathUnderAnAreaLight) {
  const Rendered lt = Render(kAreaLitCube, "lighttrace", 512, {}, 21);
  const Rendered vp = Render(kAreaLitCube, "volpath", 512, {}, 22);
  ExpectAllLayersAgree(lt, vp, "area light");
}

TEST(LightTrace, AgreesWithVolPathForDeltaLightsAndMediaAroundThem) {
  for (Fog fog : {Fog::kNone, Fog::kAroundObjects}) {
    const std::string what = fog == Fog::kNone ? "delta lights" : "delta lights in fog";
    const Rendered lt = Render(DeltaLights(fog), "lighttrace", 512, {}, 23);
    const Rendered vp = Render(DeltaLights(fog), "volpath", 512, {}, 24);
    ExpectAllLayersAgree(lt, vp, what);
    // Photons of the light inside the ink start in the ink: red passes, blue
    // is absorbed on the way out (the floor below it is red).
    const Estimate red = RegionMean(lt.film, kColorLayer, 0, 8, 10, 16, 16);
    const Estimate blue = RegionMean(lt.film, kColorLayer, 2, 8, 10, 16, 16);
    EXPECT_GT(red.mean, 1.5 * blue.mean) << what;
  }
}

TEST(LightTrace, OrderRestrictionMatchesLayers) {
  const Rendered full = Render(kAreaLitCube, "lighttrace", 256, {}, 25);
  const Rendered two = Render(kAreaLitCube, "lighttrace", 256, {{"min_order", "2"}, {"max_order", "2"}}, 26);
  ExpectLayersAgree(two.film, kColorLayer, full.film, full.film.layout().OrderLayer(2), "order 2");
  EXPECT_EQ(ImageMean(two.film, two.film.layout().OrderLayer(1), 0).mean, 0.0);
}

TEST(LightTrace, SplatsAreDeterministicAcrossThreadCounts) {
  const Rendered one = Render(DeltaLights(Fog::kCameraInside), "lighttrace", 4, {}, 5, 1);
  const Rendered two = Render(DeltaLights(Fog::kCameraInside), "lighttrace", 4, {}, 5, 2);
  const FilmLayout& layout = one.film.layout();
  for (int l = 0; l < layout.num_layers(); ++l)
    for (int p = 0; p < layout.num_pixels(); ++p)
      ASSERT_EQ(one.film.Mean(l, p), two.film.Mean(l, p)) << "layer " << l << " pixel " << p;
}

}  // namespace
}  // namespace haze::test
