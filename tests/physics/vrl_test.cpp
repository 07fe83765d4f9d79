// vrl against volpath per order layer and pixel block (index-matched and
// glass-bounded translucent spheres), against bdpt under a point light behind
// glass, its manifold NEE against light tracing from inside the glass, no
// NaN/Inf in grazing, near-parallel and intersecting configurations,
// determinism across thread counts.
//
// All pixels of a vrl pass share the pass's VRLs, so their errors are
// correlated and the film's per-pixel variances do not give the error of a
// block mean; it is estimated from the spread over independent seeds.
#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/physics/render_helpers.h"
#include "tests/physics/test_scenes.h"

namespace haze::test {
namespace {

// A configs/scenes sphere scene at 24x24 with a lower albedo (0.7 / 0.67 /
// 0.65, g = 0.3, about 3-5 mean free paths across), so every order converges fast.
std::string SmallSphere(const std::string& file) {
  std::ifstream in(std::string(HAZE_SOURCE_DIR) + "/configs/scenes/" + file);
  nlohmann::json j = nlohmann::json::parse(in);
  j["camera"]["resolution"] = {24, 24};
  j["media"][0] = {{"name", "milky"}, {"sigma_a", {0.6, 0.9, 1.2}}, {"sigma_s", {1.4, 1.8, 2.2}}, {"g", 0.3}};
  return j.dump();
}

// The errors of vrl's block means come from the spread over kSeeds renders:
// with 31 degrees of freedom a 4-sigma bound stays a ~1e-4 false alarm.
constexpr int kSeeds = 32;

struct BlockMeans {
  int blocks = 1;  // blocks x blocks over the image
  // [layer][block][channel]
  std::vector<std::vector<std::array<Estimate, 3>>> e;
};

// vrl: block means over `seeds` independent renders, errors from their spread.
BlockMeans VrlBlocks(const std::string& scene, int blocks, int seeds, int passes,
                     const std::map<std::string, std::string>& params, uint64_t seed0) {
  BlockMeans out;
  std::vector<Rendered> runs;
  for (int s = 0; s < seeds; ++s) runs.push_back(Render(scene, "vrl", passes, params, seed0 + uint64_t(s)));
  const FilmLayout& layout = runs[0].film.layout();
  const int w = layout.width(), h = layout.height(), bw = w / blocks, bh = h / blocks;
  out.blocks = blocks;
  out.e.resize(size_t(layout.num_layers()));
  for (int l = 0; l < layout.num_layers(); ++l) {
    for (int b = 0; b < blocks * blocks; ++b) {
      const int x0 = (b % blocks) * bw, y0 = (b / blocks) * bh;
      std::array<Estimate, 3> est;
      for (int c = 0; c < 3; ++c) {
        double sum = 0, sum2 = 0;
        for (const Rendered& r : runs) {
          const double m = RegionMean(r.film, l, c, x0, y0, x0 + bw, y0 + bh).mean;
          sum += m;
          sum2 += m * m;
        }
        const double mean = sum / seeds;
        const double var = std::max(0.0, (sum2 / seeds - mean * mean) * seeds / (seeds - 1));
        est[size_t(c)] = {mean, std::sqrt(var / seeds)};
      }
      out.e[size_t(l)].push_back(est);
    }
  }
  for (const Rendered& r : runs) EXPECT_EQ(r.film.discarded(), 0);
  return out;
}

// The reference's pixels are independent (volpath; bdpt where no light
// subpath reaches the camera): the film's variances give the block errors.
// Layers in `skip` are left out.
void ExpectAgreesWithReference(const BlockMeans& vrl, const Rendered& vp, const std::string& what,
                               double max_rel_se, const std::vector<int>& skip = {},
                               const std::string& reference = "volpath") {
  const FilmLayout& layout = vp.film.layout();
  const int blocks = vrl.blocks, bw = layout.width() / blocks, bh = layout.height() / blocks;
  for (int l = 0; l < layout.num_layers(); ++l) {
    if (std::find(skip.begin(), skip.end(), l) != skip.end()) continue;
    for (int b = 0; b < blocks * blocks; ++b) {
      const int x0 = (b % blocks) * bw, y0 = (b / blocks) * bh;
      for (int c = 0; c < 3; ++c) {
        const Estimate a = vrl.e[size_t(l)][size_t(b)][size_t(c)];
        const Estimate r = RegionMean(vp.film, l, c, x0, y0, x0 + bw, y0 + bh);
        const double se = std::hypot(a.se, r.se);
        const std::string where = what + " " + layout.LayerName(l) + " block " + std::to_string(b) +
                                  " channel " + std::to_string(c);
        // Blocks the medium does not reach (orders >= 1 on a floor corner) may be tiny.
        if (r.mean > 1e-3) {
          EXPECT_LT(a.se, max_rel_se * r.mean) << where << ": too noisy to be a test";
        }
        // (4 + 1 + 1 blocks) x 5 layers x 3 channels = 90 comparisons: z = 4 keeps
        // the family-wise false alarms near 1% (t with 31 dof for vrl's part).
        if (b == 0 && c == 1)
          std::cout << where << ": vrl " << a.mean << " +- " << a.se << ", " << reference << " " << r.mean
                    << " +- " << r.se << "\n";
        EXPECT_NEAR(a.mean, r.mean, 4.0 * se + 1e-9) << where << ": vrl " << a.mean << " +- " << a.se << ", "
                                                     << reference << " " << r.mean << " +- " << r.se;
      }
    }
  }
}

TEST(Vrl, AgreesWithVolPathPerOrderIndexMatched) {
  const std::string scene = SmallSphere("translucent_sphere.json");
  const BlockMeans vrl = VrlBlocks(scene, 2, kSeeds, 24, {{"vrl_paths", "128"}}, 900);
  const Rendered vp = Render(scene, "volpath", 8192, {}, 901);
  ExpectAgreesWithReference(vrl, vp, "index-matched", 0.03);
}

TEST(Vrl, AgreesWithVolPathPerOrderBehindGlass) {
  // Light reaches the medium only by refraction: single scattering and the
  // light arriving through the glass come from the phase-sampled branch.
  const std::string scene = SmallSphere("translucent_sphere_glass.json");
  const BlockMeans vrl = VrlBlocks(scene, 1, kSeeds, 48, {{"vrl_paths", "128"}}, 910);
  const Rendered vp = Render(scene, "volpath", 16384, {}, 911);
  ExpectAgreesWithReference(vrl, vp, "glass", 0.05);
}

TEST(Vrl, AgreesWithVolPathUnderPointSpotAndDirectionalLights) {
  // Delta lights only (one inside an absorbing medium, whose segments carry
  // no VRL): equiangular NEE about point and spot lights, free-flight only
  // for the directional one.
  const std::string scene = DeltaLights(Fog::kNone);
  const BlockMeans vrl = VrlBlocks(scene, 1, kSeeds, 32, {{"vrl_paths", "64"}}, 950);
  const Rendered vp = Render(scene, "volpath", 8192, {}, 951);
  ExpectAgreesWithReference(vrl, vp, "delta lights", 0.05);
}

TEST(Vrl, AgreesWithBdptPerOrderUnderAPointLightBehindGlass) {
  // The point light reaches the medium only by refraction: VRLs start at
  // the refraction, order 1 comes from manifold NEE. bdpt cannot sample
  // single scattering seen through the glass (light - glass - medium -
  // glass - camera has no connectable edge), vrl cannot sample caustics on
  // the floor (light - glass - glass - floor, order 0), so those layers and
  // the color sum are left out; the next test checks vrl's order 1 from
  // inside the glass.
  const std::string scene = SmallSphere("translucent_sphere_glass_point.json");
  const BlockMeans vrl = VrlBlocks(scene, 1, kSeeds, 32, {{"vrl_paths", "128"}}, 960);
  const Rendered bdpt = Render(scene, "bdpt", 8192, {{"max_depth", "1000"}}, 961);
  const FilmLayout& layout = bdpt.film.layout();
  EXPECT_GT(vrl.e[size_t(layout.OrderLayer(1))][0][1].mean, 0);
  ExpectAgreesWithReference(vrl, bdpt, "point light behind glass", 0.05,
                            {kColorLayer, layout.OrderLayer(0), layout.OrderLayer(1)}, "bdpt");
}

TEST(Vrl, ManifoldNeeAgreesWithLightTracingFromInsideTheGlass) {
  // A pinhole inside a glass sphere of fog, a point light outside: light
  // paths reach the camera after one refraction and one event (lighttrace's
  // connections), vrl's order 1 is manifold NEE through the curved
  // interface. The pinhole sits in a vacuum bubble: events next to it would
  // give the light tracer's 1 / d^2 connections an infinite variance. Light reflected inside the glass before
  // its one event (which MNEE's single vertex leaves out) is below 1e-3 of order 1 at this optical depth. One
  // pixel, as the light tracer splats.
  const std::string scene = R"({
    "description": "camera inside a fog-filled glass sphere, point light outside",
    "camera": {"type": "perspective", "eye": [0, 0.8, 0], "target": [0.3, 1.6, 0.2], "fov": 50,
               "resolution": [1, 1]},
    "media": [{"name": "fog", "sigma_a": [1.0, 1.5, 2.0], "sigma_s": 3, "g": 0.3},
              {"name": "vacuum", "sigma_a": 0, "sigma_s": 0}],
    "materials": [{"name": "glass", "type": "dielectric", "ior": 1.5}, {"name": "none", "type": "null"}],
    "shapes": [{"type": "sphere", "center": [0, 0.8, 0], "radius": 0.79, "material": "glass", "medium": "fog"},
               {"type": "sphere", "center": [0, 0.8, 0], "radius": 0.2, "material": "none",
                "medium": "vacuum"}],
    "lights": [{"type": "point", "position": [0.6, 3, 0.4], "intensity": 5}]
  })";
  const int order1 = FilmLayout(1, 1, 3).OrderLayer(1);
  const Rendered vrl = Render(scene, "vrl", 8000, {{"vrl_paths", "1"}, {"max_order", "1"}}, 970);
  const Rendered lt = Render(scene, "lighttrace", 4000, {{"paths", "4096"}, {"max_order", "1"}}, 971);
  for (int c = 0; c < 3; ++c) {
    const Estimate a = ImageMean(vrl.film, order1, c), r = ImageMean(lt.film, order1, c);
    const std::string where = "order.1 channel " + std::to_string(c);
    std::cout << where << ": vrl " << a.mean << " +- " << a.se << ", lighttrace " << r.mean << " +- " << r.se
              << "\n";
    EXPECT_LT(std::hypot(a.se, r.se), 0.02 * r.mean) << where << ": too noisy to be a test";
    EXPECT_NEAR(a.mean, r.mean, 4.0 * std::hypot(a.se, r.se)) << where;
  }
}

TEST(Vrl, OrderRangeSelectsLayers) {
  // min_order = max_order = 2: only VRLs with no prior event (and the
  // volpath branches' order-2 paths) contribute.
  const std::string scene = SmallSphere("translucent_sphere.json");
  const Rendered r = Render(scene, "vrl", 8, {{"min_order", "2"}, {"max_order", "2"}}, 920);
  const FilmLayout& layout = r.film.layout();
  for (int l = 1; l < layout.num_layers(); ++l) {
    const Estimate e = ImageMean(r.film, l, 1);
    if (l == layout.OrderLayer(2))
      EXPECT_GT(e.mean, 0) << layout.LayerName(l);
    else
      EXPECT_EQ(e.mean, 0) << layout.LayerName(l);
  }
}

// Fog everywhere; an orthographic camera looks along +x, a point light sits
// on its central ray (VRLs start on camera rays: intersecting lines, and
// those leaving along +-x are nearly parallel to them), a spot grazes a
// floor tilted almost along the view.
const char* kGrazing = R"({
  "description": "grazing, parallel and intersecting VRL configurations",
  "camera": {"type": "orthographic", "eye": [-3, 0.5, 0], "target": [3, 0.5, 0], "extent": 1.0,
             "resolution": [8, 8]},
  "camera_medium": "fog",
  "media": [{"name": "fog", "sigma_a": [0.05, 0.1, 0.2], "sigma_s": 0.6, "g": 0.8},
            {"name": "dense", "sigma_a": 0.1, "sigma_s": 20, "g": -0.5}],
  "materials": [{"name": "floor", "type": "diffuse", "reflectance": 0.8},
                {"name": "glass", "type": "dielectric", "ior": 1.33},
                {"name": "null", "type": "null"}],
  "shapes": [
    {"type": "rectangle", "center": [0, 0.02, 0], "u": [8, 0.01, 0], "v": [0, 0, 8], "material": "floor"},
    {"type": "box", "min": [1, 0.2, -0.3], "max": [1.01, 0.8, 0.3], "material": "glass", "medium": "dense"},
    {"type": "sphere", "center": [-1, 0.5, 0], "radius": 0.2, "material": "null", "medium": "dense"}
  ],
  "lights": [
    {"type": "point", "position": [0, 0.5, 0], "intensity": 2},
    {"type": "spot", "position": [-4, 0.03, 0], "target": [4, 0.02, 0], "intensity": 5, "cone_degrees": 10,
     "falloff_degrees": 5}
  ]
})";

TEST(Vrl, NoNanOrInfInGrazingParallelAndIntersectingConfigurations) {
  const Rendered r = Render(kGrazing, "vrl", 16, {{"vrl_paths", "64"}}, 930);
  EXPECT_EQ(r.film.discarded(), 0);
  const FilmLayout& layout = r.film.layout();
  for (int l = 0; l < layout.num_layers(); ++l)
    for (int p = 0; p < layout.num_pixels(); ++p) {
      const RGB m = r.film.Mean(l, p);
      EXPECT_TRUE(m.IsFinite() && m.MinComponent() >= 0) << layout.LayerName(l) << " pixel " << p;
    }
  EXPECT_GT(ImageMean(r.film, layout.OrderLayer(2), 1).mean, 0);
}

TEST(Vrl, DeterministicForAnyThreadCount) {
  const std::string scene = SmallSphere("translucent_sphere_glass.json");
  const Rendered one = Render(scene, "vrl", 3, {{"vrl_paths", "40"}}, 940, 1);
  const Rendered two = Render(scene, "vrl", 3, {{"vrl_paths", "40"}}, 940, 2);
  const FilmLayout& layout = one.film.layout();
  for (int l = 0; l < layout.num_layers(); ++l)
    for (int p = 0; p < layout.num_pixels(); ++p)
      ASSERT_EQ(one.film.Mean(l, p), two.film.Mean(l, p)) << layout.LayerName(l) << " pixel " << p;
}

}  // namespace
}  // namespace haze::test
