// lighttrace against volpath on scenes both can render, per pixel block and
// per scattering-order layer; light-emission sampling of every light type;
// determinism of the splat accumulation.
#include <string>

#include <gtest/gtest.h>

#include "tests/physics/render_helpers.h"
#include "tests/physics/test_scenes.h"

namespace haze::test {
namespace {


// A point light inside an index-matched absorbing sphere (its photons start
// inside a medium) and, without fog, a scattering sphere lit by a spot and a
// directional light. With fog the camera sits in a thin medium filling space,
// kept away from the point light by the ink around it.
// (A delta light inside a *scattering* medium gives volpath's next-event
// estimate infinite variance (1/d^2 at nearby vertices), which no
// standard-error test can judge; the tests keep scattering away from them.)
std::string DeltaLights(bool fog) {
  return std::string(R"({
  "description": "delta lights, one inside a medium",
  "camera": {"eye": [0, 1.5, 4], "target": [0, 0.5, 0], "fov": 40, "resolution": [16, 16]},)") +
         (fog ? R"("camera_medium": "fog",)" : "") + R"(
  "media": [{"name": "juice", "sigma_a": [0.1, 0.3, 0.6], "sigma_s": 2.0, "g": -0.2},
            {"name": "ink", "sigma_a": [0.5, 1.0, 2.0], "sigma_s": 0},
            {"name": "fog", "sigma_a": 0.01, "sigma_s": 0.05, "g": 0.5}],
  "materials": [{"name": "boundary", "type": "null"}, {"name": "floor", "type": "diffuse", "reflectance": 0.5}],
  "shapes": [
    {"type": "sphere", "center": [-0.4, 0.5, 0], "radius": 0.5, "material": "boundary", "medium": "juice"},
    {"type": "sphere", "center": [0.8, 0.4, 0.3], "radius": 0.4, "material": "boundary", "medium": "ink"},
    {"type": "rectangle", "center": [0, 0, 0], "u": [0, 0, 8], "v": [8, 0, 0], "material": "floor"}
  ],
  "lights": [
    {"type": "point", "position": [0.85, 0.45, 0.3], "intensity": 3})" +
         (fog ? "" : R"(,
    {"type": "spot", "position": [-1.5, 2.5, 1], "target": [-0.4, 0, 0], "intensity": 6, "cone_degrees": 30,
     "falloff_degrees": 20},
    {"type": "directional", "direction": [-1, -2, -0.5], "irradiance": 0.5})") +
         R"(
  ]
})";
}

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
  for (bool fog : {false, true}) {
    const std::string what = fog ? "delta lights in fog" : "delta lights";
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
  const Rendered one = Render(DeltaLights(true), "lighttrace", 4, {}, 5, 1);
  const Rendered two = Render(DeltaLights(true), "lighttrace", 4, {}, 5, 2);
  const FilmLayout& layout = one.film.layout();
  for (int l = 0; l < layout.num_layers(); ++l)
    for (int p = 0; p < layout.num_pixels(); ++p)
      ASSERT_EQ(one.film.Mean(l, p), two.film.Mean(l, p)) << "layer " << l << " pixel " << p;
}

}  // namespace
}  // namespace haze::test
