// upbp against bdpt (the unbiased reference) per order layer: an
// index-matched sphere, a glass sphere under an area light and under a point
// light; each estimator alone on the path class it can sample; the debug
// layers partition color; determinism across thread counts; the MIS prefix
// sums leave the image as the full walk per estimate gives it.
//
// The merging estimators are biased by their kernel radius. The radii here
// (0.4-1 % of the scene's bounding radius, shrinking per pass) are small
// against the media's mean free paths (>= 0.2), so the remaining bias is
// well under the tests' standard errors; a test at a large radius checks
// that the comparison can fail.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "tests/physics/ms_test_scenes.h"
#include "tests/physics/render_helpers.h"
#include "tests/physics/test_scenes.h"

namespace haze::test {
namespace {

// An index-matched scattering sphere on a diffuse floor under an area light.
constexpr const char* kMatchedSphere = R"({
  "description": "index-matched scattering sphere under an area light",
  "camera": {"eye": [0, 1.0, 3], "target": [0, 0.45, 0], "fov": 35, "resolution": [16, 16]},
  "media": [{"name": "milk", "sigma_a": [0.02, 0.05, 0.1], "sigma_s": [2.0, 2.5, 3.0], "g": 0.3}],
  "materials": [{"name": "boundary", "type": "null"}, {"name": "floor", "type": "diffuse", "reflectance": 0.5},
                {"name": "lamp", "type": "diffuse", "reflectance": 0}],
  "shapes": [
    {"type": "sphere", "center": [0, 0.5, 0], "radius": 0.5, "material": "boundary", "medium": "milk"},
    {"type": "rectangle", "center": [0, 0, 0], "u": [0, 0, 6], "v": [6, 0, 0], "material": "floor"},
    {"type": "rectangle", "center": [0, 2.5, 0], "u": [2, 0, 0], "v": [0, 0, 2], "material": "lamp", "emission": 4}
  ]
})";

// The glass sphere of test_scenes.h under its area lamp, or a point light.
const std::string kGlassArea = GlassScene("", kLamp);
const std::string kGlassPoint =
    GlassScene(R"({"type": "point", "position": [0.8, 1.6, 0.6], "intensity": 4})");

const std::map<std::string, std::string> kSmallRadii{
    {"max_depth", "16"}, {"radius", "0.004"}, {"radius_pb2d", "0.006"}, {"radius_bb1d", "0.004"}};

std::map<std::string, std::string> With(std::map<std::string, std::string> p,
                                        const std::map<std::string, std::string>& more) {
  for (const auto& [k, v] : more) p[k] = v;
  return p;
}

// Every order layer (and color) of a against b in blocks of block x block pixels.
void ExpectOrderLayersAgree(const Rendered& a, const Rendered& b, const std::string& what,
                            int first_order = 0, int block = 4) {
  const FilmLayout& la = a.film.layout();
  if (first_order == 0) ExpectLayersAgree(a.film, kColorLayer, b.film, kColorLayer, what + " color", block);
  for (int order = first_order; order <= la.order_buckets(); ++order)
    ExpectLayersAgree(a.film, la.OrderLayer(order), b.film, b.film.layout().OrderLayer(order),
                      what + " " + la.LayerName(la.OrderLayer(order)), block);
}

TEST(Upbp, AgreesWithBdptOnAnIndexMatchedSphere) {
  const Rendered up = Render(kMatchedSphere, "upbp", 1024, kSmallRadii, 71);
  const Rendered bd = Render(kMatchedSphere, "bdpt", 1024, {{"max_depth", "16"}}, 52);
  ExpectOrderLayersAgree(up, bd, "matched sphere");
}

TEST(Upbp, AgreesWithBdptBehindGlassUnderAnAreaLight) {
  const Rendered up = Render(kGlassArea, "upbp", 2048, kSmallRadii, 53);
  const Rendered bd = Render(kGlassArea, "bdpt", 2048, {{"max_depth", "16"}}, 54);
  ExpectOrderLayersAgree(up, bd, "glass, area light", 0, 8);
}

// Light from a point light that reaches the medium only through the glass
// (light -> glass -> medium -> glass -> camera) is beyond bdpt: no emitter
// to hit, no connection through a dielectric. The merging estimators sample
// it; the reference for orders >= 1 is vrl, whose manifold next-event
// estimation connects medium points to the light through the glass. vrl
// renders no caustics on the floor, bdpt does (light tracing): the reference
// for order 0.
TEST(Upbp, AgreesWithVrlAndBdptBehindGlassUnderAPointLight) {
  const Rendered up = Render(kGlassPoint, "upbp", 2048, kSmallRadii, 55);
  const Rendered vrl = Render(kGlassPoint, "vrl", 512, {{"max_depth", "16"}}, 56);
  ExpectOrderLayersAgree(up, vrl, "glass, point light", 1, 8);
  const Rendered bd = Render(kGlassPoint, "bdpt", 2048, {{"max_depth", "16"}}, 67);
  const int order0 = up.film.layout().OrderLayer(0);
  ExpectLayersAgree(up.film, order0, bd.film, order0, "glass, point light order.0", 8);
}

// Alone (the others off, MIS among its own techniques) each estimator
// estimates the paths it can sample: the volumetric ones every path with a
// medium vertex (orders >= 1), surface photons the surface-only paths here
// (order 0: the lamp is out of view, so every such path has a diffuse
// vertex), bpt all of them. Orders >= 2 check that the merges at different
// vertices of one path weigh the same path: when the camera density of a
// photon was taken at the camera's own vertex instead, pp3d and pb2d read
// 4-12 % high there (their equal-weight versions did not).
TEST(Upbp, EachEstimatorAloneEstimatesItsPathClass) {
  const std::map<std::string, std::string> depth{{"max_depth", "16"}};
  const Rendered bd = Render(kMatchedSphere, "bdpt", 2048, depth, 57);
  const std::map<std::string, std::string> off{{"bpt", "false"},  {"surf", "false"}, {"pp3d", "false"},
                                               {"pb2d", "false"}, {"bb1d", "false"}, {"radius", "0.005"}};
  auto alone = [&](const std::string& estimator, std::map<std::string, std::string> more) {
    more[estimator] = "true";
    return Render(kMatchedSphere, "upbp", 2048, With(With(depth, off), more), 58);
  };
  ExpectOrderLayersAgree(alone("bb1d", {{"beam_paths", "256"}}), bd, "bb1d alone", 1, 8);
  ExpectOrderLayersAgree(alone("pb2d", {}), bd, "pb2d alone", 1, 8);
  ExpectOrderLayersAgree(alone("pp3d", {{"radius_pp3d", "0.01"}}), bd, "pp3d alone", 1, 8);
  const Rendered surf = alone("surf", {{"radius_surf", "0.01"}});
  const FilmLayout& l = surf.film.layout();
  ExpectLayersAgree(surf.film, l.OrderLayer(0), bd.film, l.OrderLayer(0), "surf alone order.0", 8);
  ExpectOrderLayersAgree(alone("bpt", {}), bd, "bpt alone", 0, 8);
}

// Merges at different vertices of one path must weigh the same path. With
// the radius fixed, kernel bias is the same under any weighting of two
// merges that share it, so the power heuristic must match equal weights on
// the order-2 paths (light, medium, medium, camera) of a depth-2 render.
// Taking the camera's density at its own vertex instead of the photon's
// made the power heuristic read 9 % above equal weights here.
TEST(Upbp, MergesAtDifferentVerticesWeighTheSamePath) {
  for (const char* estimator : {"pb2d", "pp3d"}) {
    std::map<std::string, std::string> p{{"max_depth", "2"}, {"bpt", "false"},     {"surf", "false"},
                                         {"pp3d", "false"},  {"pb2d", "false"},    {"bb1d", "false"},
                                         {"radius", "0.01"}, {"radius_alpha", "1"}};
    p[estimator] = "true";
    const Rendered power = Render(kMatchedSphere, "upbp", 8192, p, 68);
    p["mis"] = "none";
    const Rendered equal = Render(kMatchedSphere, "upbp", 8192, p, 69);
    const int layer = power.film.layout().OrderLayer(2);
    for (int c = 0; c < 3; ++c) {
      const Estimate a = RegionMean(power.film, layer, c, 0, 0, 16, 16);
      const Estimate b = RegionMean(equal.film, layer, c, 0, 0, 16, 16);
      EXPECT_NEAR(a.mean, b.mean, 4 * std::hypot(a.se, b.se)) << estimator << " channel " << c;
    }
  }
}

// bpt alone is bdpt: behind glass, where connections cannot cross the
// dielectric and emitter hits and light tracing carry the medium.
TEST(Upbp, BptAloneMatchesBdptBehindGlass) {
  const std::map<std::string, std::string> p{
      {"max_depth", "16"}, {"surf", "false"}, {"pp3d", "false"}, {"pb2d", "false"}, {"bb1d", "false"}};
  for (const std::string* scene : {&kGlassArea, &kGlassPoint}) {
    const Rendered up = Render(*scene, "upbp", 2048, p, 65);
    const Rendered bd = Render(*scene, "bdpt", 2048, {{"max_depth", "16"}}, 66);
    ExpectOrderLayersAgree(up, bd, std::string("bpt alone, ") + (scene == &kGlassArea ? "area" : "point"), 0,
                           8);
  }
}

TEST(Upbp, LargeRadiiAreDetectablyBiased) {
  // The comparison above can fail: at a radius of 30 % of the scene the
  // volumetric estimators blur the sphere's edge into the background.
  const Rendered bd = Render(kMatchedSphere, "bdpt", 256, {{"max_depth", "16"}}, 61);
  const Rendered up = Render(kMatchedSphere, "upbp", 128,
                             {{"max_depth", "16"},
                              {"bpt", "false"},
                              {"surf", "false"},
                              {"pb2d", "false"},
                              {"bb1d", "false"},
                              {"radius", "0.3"},
                              {"radius_alpha", "1"}},
                             62);
  int far = 0;
  const int layer = up.film.layout().OrderLayer(1);
  for (int p = 0; p < 256; ++p) {
    const double d = up.film.Mean(layer, p).g - bd.film.Mean(layer, p).g;
    const double se = std::sqrt(up.film.VarianceOfMean(layer, p).g + bd.film.VarianceOfMean(layer, p).g);
    if (std::abs(d) > 5 * se + 1e-9) ++far;
  }
  EXPECT_GT(far, 20);
}

TEST(Upbp, DebugLayersPartitionColor) {
  const Rendered up = Render(kMatchedSphere, "upbp", 16, kSmallRadii, 63);
  const FilmLayout& l = up.film.layout();
  ASSERT_EQ(l.num_extra_layers(), 5);
  EXPECT_EQ(l.LayerName(l.ExtraLayer(0)), "upbp.bpt");
  double shares[5] = {0, 0, 0, 0, 0};
  for (int p = 0; p < l.num_pixels(); ++p) {
    double sum = 0;
    for (int k = 0; k < 5; ++k) {
      const double v = up.film.Mean(l.ExtraLayer(k), p).r;
      sum += v;
      shares[k] += v;
    }
    EXPECT_NEAR(sum, up.film.Mean(kColorLayer, p).r, 1e-4 * (1 + std::abs(sum))) << "pixel " << p;
  }
  for (int k = 0; k < 5; ++k)
    EXPECT_GT(shares[k], 0) << l.LayerName(l.ExtraLayer(k)) << " contributes nothing";
}

TEST(Upbp, DeterministicAcrossThreadCounts) {
  const auto params = With(kSmallRadii, {{"light_paths", "300"}});  // not a multiple of the chunk size
  const Rendered one = Render(kGlassArea, "upbp", 3, params, 64, 1);
  const Rendered two = Render(kGlassArea, "upbp", 3, params, 64, 2);
  EXPECT_TRUE(one.film.SameState(two.film));
}

// Same seeds, so the same estimates: only the weights' arithmetic differs
// (their sums regrouped). Media of 1-30 mean free paths, behind glass and
// index-matched, with short and long beams of either kind.
TEST(Upbp, MisPrefixSumsGiveTheFullWalksImage) {
  struct Case {
    std::string name, scene;
    std::map<std::string, std::string> params;
  };
  const std::vector<Case> cases = {
      {"matched sphere", kMatchedSphere, kSmallRadii},
      {"glass, area light", kGlassArea,
       With(kSmallRadii, {{"photon_beams", "long"}, {"query_beams", "short"}})},
      {"glass, point light", kGlassPoint, kSmallRadii},
      {"dense glass sphere", DenseSphere(20, true), With(kSmallRadii, {{"max_depth", "64"}})},
  };
  for (const Case& c : cases) {
    const Rendered prefix = Render(c.scene, "upbp", 2, c.params, 70);
    const Rendered walk = Render(c.scene, "upbp", 2, With(c.params, {{"mis_prefix", "false"}}), 70);
    const FilmLayout& l = prefix.film.layout();
    std::vector<int> layers = {kColorLayer};
    for (int k = 0; k < l.num_extra_layers(); ++k) layers.push_back(l.ExtraLayer(k));
    double total = 0;
    for (int layer : layers)
      for (int p = 0; p < l.num_pixels(); ++p) {
        const RGB a = prefix.film.Mean(layer, p), b = walk.film.Mean(layer, p);
        total += b.r + b.g + b.b;
        for (int ch = 0; ch < 3; ++ch)
          ASSERT_NEAR(a[ch], b[ch], 1e-9 * (std::abs(b[ch]) + 1e-6))
              << c.name << ", layer " << l.LayerName(layer) << ", pixel " << p << ", channel " << ch;
      }
    EXPECT_GT(total, 0) << c.name;
  }
}

TEST(Upbp, RefusesWhatItCannotRender) {
  const std::string directional =
      GlassScene(R"({"type": "directional", "direction": [0, -1, 0], "irradiance": 1})");
  EXPECT_THROW(Render(directional, "upbp", 1), std::invalid_argument);
  EXPECT_THROW(
      Render(kMatchedSphere, "upbp", 1,
             {{"bpt", "false"}, {"surf", "false"}, {"pp3d", "false"}, {"pb2d", "false"}, {"bb1d", "false"}}),
      std::invalid_argument);
}

}  // namespace
}  // namespace haze::test
