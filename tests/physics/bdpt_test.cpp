// bdpt against volpath (and lighttrace) on scenes they can all render, per
// pixel block and per order layer; the eta^2 law behind glass; linearity in
// the light; MIS variants; determinism of the t = 1 splats; the MIS prefix
// sums leave the image as the full ratio walk gives it.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/physics/render_helpers.h"
#include "tests/physics/test_scenes.h"

namespace haze::test {
namespace {

void ExpectAllLayersAgree(const Rendered& a, const Rendered& b, const std::string& what, int block = 4) {
  const FilmLayout& layout = a.film.layout();
  for (int l = 0; l < layout.num_layers(); ++l)
    ExpectLayersAgree(a.film, l, b.film, l, what + " " + layout.LayerName(l), block);
}

TEST(Bdpt, AgreesWithVolPathUnderAnAreaLight) {
  const std::map<std::string, std::string> depth{{"max_depth", "24"}};
  const Rendered bd = Render(kAreaLitCube, "bdpt", 256, depth, 41);
  const Rendered vp = Render(kAreaLitCube, "volpath", 1024, depth, 42);
  ExpectAllLayersAgree(bd, vp, "cube");
}

TEST(Bdpt, AnEmitterSeenDirectlyReadsItsRadianceOnce) {
  // Every camera ray hits the lamp: s = 0 finds it with weight 1, exactly
  // (its light-tracing twin s = t = 1 once added it a second time). The
  // camera's wall behind is black, so nothing else reaches the pixels.
  const char* scene = R"({
    "description": "camera facing a lamp",
    "camera": {"eye": [0, 0, 0], "target": [0, 0, 1], "fov": 30, "resolution": [8, 8]},
    "materials": [{"name": "lamp", "type": "diffuse", "reflectance": 0}],
    "shapes": [{"type": "rectangle", "center": [0, 0, 2], "u": [0, 4, 0], "v": [4, 0, 0], "material": "lamp",
                "emission": [3, 2, 1]}]
  })";
  for (const char* mis : {"power", "balance", "none"}) {
    const Rendered bd = Render(scene, "bdpt", 4, {{"mis", mis}}, 47);
    for (int p = 0; p < bd.film.layout().num_pixels(); ++p) {
      const RGB c = bd.film.Mean(kColorLayer, p);
      EXPECT_NEAR(c[0], 3, 1e-9) << "mis " << mis << " pixel " << p;
      EXPECT_NEAR(c[1], 2, 1e-9) << "mis " << mis << " pixel " << p;
      EXPECT_NEAR(c[2], 1, 1e-9) << "mis " << mis << " pixel " << p;
    }
  }
}

TEST(Bdpt, AgreesWithVolPathBehindGlass) {
  const std::map<std::string, std::string> depth{{"max_depth", "24"}};
  const Rendered bd = Render(GlassScene("", kLamp), "bdpt", 512, depth, 43);
  const Rendered vp = Render(GlassScene("", kLamp), "volpath", 2048, depth, 44);
  ExpectAllLayersAgree(bd, vp, "glass", 8);
}

TEST(Bdpt, MisHeuristicsAgree) {
  const Rendered power = Render(kAreaLitCube, "bdpt", 256, {{"max_depth", "12"}}, 45);
  for (const char* mis : {"balance", "none"}) {
    const Rendered other = Render(kAreaLitCube, "bdpt", 256, {{"max_depth", "12"}, {"mis", mis}}, 46);
    ExpectAllLayersAgree(other, power, std::string("mis=") + mis);
  }
}

// A scattering cube floating above a diffuse floor under an area light: no
// medium vertex is ever near a surface vertex.
const char* kFloatingCube = R"({
  "description": "scattering cube floating above the floor",
  "camera": {"eye": [0, 1.4, 3], "target": [0, 0.5, 0], "fov": 40, "resolution": [16, 16]},
  "media": [{"name": "milk", "sigma_a": [0.05, 0.1, 0.2], "sigma_s": [1.0, 1.3, 1.6], "g": 0.4}],
  "materials": [{"name": "boundary", "type": "null"}, {"name": "floor", "type": "diffuse", "reflectance": 0.7},
                {"name": "lamp", "type": "diffuse", "reflectance": 0}],
  "shapes": [
    {"type": "box", "min": [-0.5, 0.4, -0.5], "max": [0.5, 1.2, 0.5], "material": "boundary", "medium": "milk"},
    {"type": "rectangle", "center": [0, 0, 0], "u": [0, 0, 6], "v": [6, 0, 0], "material": "floor"},
    {"type": "rectangle", "center": [0.8, 2.3, 0.5], "u": [1.6, 0, 0], "v": [0, 0, 1.6], "material": "lamp",
     "emission": 4}
  ]
})";

TEST(Bdpt, EachStrategyAloneEstimatesItsPathLength) {
  // One strategy without MIS weights is an unbiased estimator of its path
  // class, but connecting two medium vertices (G ~ 1/d^2 with pair distances
  // ~ d^2 dd in a volume) has infinite variance that no standard error can
  // judge. So at most one volume event per path (max_order = 1) in a scene
  // whose media keep away from surfaces; MIS over many orders is tested
  // above against volpath.
  // volpath's image of paths with exactly k events: its images at max_depth
  // k and k - 1 subtracted (independent seeds).
  std::vector<Rendered> vp;
  for (int k = 0; k <= 3; ++k)
    vp.push_back(Render(kFloatingCube, "volpath", 2048,
                        {{"max_depth", std::to_string(k)}, {"max_order", "1"}}, 60 + uint64_t(k)));
  // Path lengths 2..4 (edges), i.e. 1..3 events: every (s, t) with s + t = k + 2.
  for (int k = 1; k <= 3; ++k) {
    for (int s = 0; s <= k + 1; ++s) {
      const int t = k + 2 - s;
      const std::map<std::string, std::string> strategy{{"max_depth", std::to_string(k)},
                                                        {"max_order", "1"},
                                                        {"strategy_s", std::to_string(s)},
                                                        {"strategy_t", std::to_string(t)}};
      // Hitting the lamp unaided (s = 0) is the noisiest strategy.
      const Rendered bd =
          Render(kFloatingCube, "bdpt", s == 0 ? 8192 : 1024, strategy, 70 + uint64_t(10 * k + s));
      const std::string what = "(s,t) = (" + std::to_string(s) + "," + std::to_string(t) + ")";
      const Estimate all = ImageMean(bd.film, kColorLayer, 1);
      EXPECT_LT(all.se, 0.05 * all.mean) << what << ": too noisy to be a test";
      for (int by = 0; by < 16; by += 8) {
        for (int bx = 0; bx < 16; bx += 8) {
          for (int c = 0; c < 3; ++c) {
            const Estimate b = RegionMean(bd.film, kColorLayer, c, bx, by, bx + 8, by + 8);
            const Estimate hi = RegionMean(vp[size_t(k)].film, kColorLayer, c, bx, by, bx + 8, by + 8);
            const Estimate lo = RegionMean(vp[size_t(k - 1)].film, kColorLayer, c, bx, by, bx + 8, by + 8);
            const double se = std::sqrt(b.se * b.se + hi.se * hi.se + lo.se * lo.se);
            EXPECT_NEAR(b.mean, hi.mean - lo.mean, 4.2 * se + 1e-9)
                << what << " block (" << bx << "," << by << ") channel " << c;
          }
        }
      }
    }
  }
}

TEST(Bdpt, AgreesWithLightTraceAndVolPathForAPointLightInAMedium) {
  // A point light inside an absorbing sphere, in a fog around the objects.
  const std::map<std::string, std::string> depth{{"max_depth", "24"}};
  const Rendered bd = Render(DeltaLights(Fog::kAroundObjects), "bdpt", 256, depth, 47);
  const Rendered lt = Render(DeltaLights(Fog::kAroundObjects), "lighttrace", 512, depth, 48);
  const Rendered vp = Render(DeltaLights(Fog::kAroundObjects), "volpath", 512, depth, 50);
  ExpectAllLayersAgree(bd, lt, "vs lighttrace");
  ExpectAllLayersAgree(bd, vp, "vs volpath");
}

TEST(Bdpt, AgreesWithVolPathWithTheCameraInFog) {
  // Camera vertices start in a medium: the camera's medium stack and the
  // connections through fog (lighttrace is left out, see DeltaLights()).
  const std::map<std::string, std::string> depth{{"max_depth", "24"}};
  const Rendered bd = Render(DeltaLights(Fog::kCameraInside), "bdpt", 256, depth, 51);
  const Rendered vp = Render(DeltaLights(Fog::kCameraInside), "volpath", 1024, depth, 52);
  ExpectAllLayersAgree(bd, vp, "camera in fog");
}

TEST(Bdpt, PointLightInsideGlassLightsTheMediumLinearly) {
  // The paper's setting: a point light whose light reaches the camera only
  // through the medium behind glass. No other method here renders it.
  const auto scene = [](double intensity) {
    return GlassScene(R"({"type": "point", "position": [0.05, 0.5, 0.1], "intensity": )" +
                      std::to_string(intensity) + "}");
  };
  const Rendered one = Render(scene(1.0), "bdpt", 16, {}, 49);
  const Rendered two = Render(scene(2.0), "bdpt", 16, {}, 49);
  // The sphere (image centre) glows through its scattering orders.
  EXPECT_GT(RegionMean(one.film, one.film.layout().OrderLayer(3), 0, 6, 6, 10, 10).mean, 1e-3);
  // Linear in the light: the same random decisions, twice the value.
  for (int p = 0; p < one.film.layout().num_pixels(); ++p)
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(two.film.Mean(kColorLayer, p)[c], 2.0 * one.film.Mean(kColorLayer, p)[c],
                  1e-5 * one.film.Mean(kColorLayer, p)[c] + 1e-12);
}

// A small milky ball behind glass, alone in the scene, seen from `eye` and
// lit by a spot at `lamp` whose full-intensity cone covers the ball (so it
// acts on the ball as a point light of that intensity would).
std::string ReciprocityScene(const std::string& eye, double fov, const std::string& lamp) {
  return R"({
    "description": "reciprocity",
    "camera": {"eye": )" +
         eye + R"(, "target": [0, 0, 0], "fov": )" + std::to_string(fov) + R"(,
               "resolution": [16, 16]},
    "media": [{"name": "milk", "sigma_a": [1, 2, 4], "sigma_s": 15, "g": 0.3}],
    "materials": [{"name": "glass", "type": "dielectric", "ior": 1.5}],
    "shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 0.1, "material": "glass", "medium": "milk"}],
    "lights": [{"type": "spot", "position": )" +
         lamp + R"(, "target": [0, 0, 0], "intensity": 1,
                "cone_degrees": 4}]
  })";
}

// The integral of the measured radiance over the camera's solid angle,
// sum_pixels value * (image-plane area per pixel): for a pinhole that sees
// the whole ball within 2 degrees of its axis, the cos^-3 of the change from
// image-plane area to solid angle stays below 1.002.
Estimate RadianceOverSolidAngle(const Rendered& r, int channel) {
  const Camera& cam = r.scene->camera;
  const double plane_area = 4 * cam.half_w * cam.half_h;
  Estimate e = ImageMean(r.film, kColorLayer, channel);
  return {e.mean * plane_area, e.se * plane_area};
}

TEST(Bdpt, ReciprocityOfLightAndCamera) {
  // Light from A measured at B equals light from B measured at A (the ball
  // is the only object; direct light is not measured in either). A and B
  // are at different distances and 106 degrees apart, through glass.
  const std::string a = "[0, 0.6, 2.9]", b = "[4.6, 0.5, -1.5]";
  const Rendered ab = Render(ReciprocityScene(b, 3.0, a), "bdpt", 4096, {}, 81);
  const Rendered ba = Render(ReciprocityScene(a, 4.6, b), "bdpt", 4096, {}, 82);
  for (int c = 0; c < 3; ++c) {
    const Estimate x = RadianceOverSolidAngle(ab, c), y = RadianceOverSolidAngle(ba, c);
    EXPECT_LT(x.se, 0.03 * x.mean) << "channel " << c << ": too noisy to be a test";
    EXPECT_NEAR(x.mean, y.mean, 4.2 * std::hypot(x.se, y.se) + 2e-3 * x.mean) << "channel " << c;
  }
}

TEST(Bdpt, DeterministicAcrossThreadCounts) {
  const Rendered one = Render(kAreaLitCube, "bdpt", 3, {}, 5, 1);
  const Rendered two = Render(kAreaLitCube, "bdpt", 3, {}, 5, 2);
  const FilmLayout& layout = one.film.layout();
  for (int l = 0; l < layout.num_layers(); ++l)
    for (int p = 0; p < layout.num_pixels(); ++p)
      ASSERT_EQ(one.film.Mean(l, p), two.film.Mean(l, p)) << "layer " << l << " pixel " << p;
}

TEST(Bdpt, MisPrefixSumsGiveTheFullWalksImage) {
  // Same seeds, so the same paths: only the weights' sums are regrouped.
  // Area and point lights, glass, the camera in fog; long paths (max_depth 24).
  const std::vector<std::pair<std::string, std::string>> scenes = {
      {"cube", kAreaLitCube},
      {"glass", GlassScene("", kLamp)},
      {"point light in a medium", DeltaLights(Fog::kAroundObjects)},
      {"camera in fog", DeltaLights(Fog::kCameraInside)}};
  for (const auto& [name, scene] : scenes)
    for (const char* mis : {"power", "balance"}) {
      const std::map<std::string, std::string> params{{"max_depth", "24"}, {"mis", mis}};
      std::map<std::string, std::string> walk_params = params;
      walk_params["mis_prefix"] = "false";
      const Rendered prefix = Render(scene, "bdpt", 2, params, 49);
      const Rendered walk = Render(scene, "bdpt", 2, walk_params, 49);
      const FilmLayout& layout = prefix.film.layout();
      double total = 0;
      for (int l = 0; l < layout.num_layers(); ++l)
        for (int p = 0; p < layout.num_pixels(); ++p) {
          const RGB a = prefix.film.Mean(l, p), b = walk.film.Mean(l, p);
          total += b[0] + b[1] + b[2];
          for (int c = 0; c < 3; ++c)
            ASSERT_NEAR(a[c], b[c], 1e-9 * (std::abs(b[c]) + 1e-6))
                << name << ", mis " << mis << ", layer " << layout.LayerName(l) << ", pixel " << p;
        }
      EXPECT_GT(total, 0) << name;
    }
}

TEST(Bdpt, RefusesWhatItCannotRender) {
  const std::string directional = R"({"type": "directional", "direction": [0, -1, 0], "irradiance": 1})";
  EXPECT_THROW(Render(GlassScene(directional), "bdpt", 1), std::invalid_argument);
}

}  // namespace
}  // namespace haze::test
