// Stability where methods fail: every integrator over a grid of
// albedo, g, optical thickness and boundary IOR, at grazing light and view,
// at a tiny resolution. No NaN/Inf contribution (the film counts what it
// would discard), no negative or non-finite pixel, no crash or hang (path
// lengths are capped: this checks stability, not accuracy). vrl_ms and
// upbp_ms build small tables (2^10 photons) for each albedo, g and extent.
#include <cmath>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "tests/common/temp_dir.h"
#include "tests/physics/render_helpers.h"

namespace haze::test {
namespace {

std::string SlabScene(double albedo, double g, double thickness, double ior) {
  // A 1-unit-thick slab (sigma_t = thickness), 6 wide, lit and seen at
  // about 80 degrees from its normal.
  const double sigma_s = albedo * thickness, sigma_a = (1 - albedo) * thickness;
  const std::string material =
      ior == 1.0 ? R"({"name": "boundary", "type": "null"})"
                 : R"({"name": "boundary", "type": "dielectric", "ior": )" + std::to_string(ior) + "}";
  return R"({
    "description": "stability slab",
    "camera": {"eye": [0, 1.2, 6], "target": [0, 0, 0], "fov": 30, "resolution": [16, 16]},
    "media": [{"name": "m", "sigma_a": )" +
         std::to_string(sigma_a) + R"(, "sigma_s": )" + std::to_string(sigma_s) + R"(, "g": )" +
         std::to_string(g) + R"(}],
    "materials": [)" +
         material + R"(, {"name": "lamp", "type": "diffuse", "reflectance": 0},
                  {"name": "floor", "type": "diffuse", "reflectance": 0.5}],
    "shapes": [
      {"type": "box", "min": [-3, 0, -3], "max": [3, 1, 3], "material": "boundary", "medium": "m"},
      {"type": "rectangle", "center": [0, -0.01, 0], "u": [20, 0, 0], "v": [0, 0, 20], "material": "floor"},
      {"type": "rectangle", "center": [-8, 2.0, 3.5], "u": [0, 1, 0], "v": [0, 0, 4], "material": "lamp",
       "emission": 5}
    ]
  })";
}

TEST(Stability, NoNonFiniteOrNegativeRadianceAnywhereOnTheGrid) {
  TempDir tables;  // vrl_ms, upbp_ms: one small table per albedo, g and extent
  int renders = 0;
  for (double albedo : {0.01, 0.5, 0.999})
    for (double g : {-0.9, 0.0, 0.95})
      for (double thickness : {0.1, 10.0, 100.0})
        for (double ior : {1.0, 1.5, 2.4})
          for (const std::string integrator :
               {"volpath", "lighttrace", "bdpt", "vrl", "vrl_ms", "upbp", "upbp_ms"}) {
            const std::string what = integrator + " albedo " + std::to_string(albedo) + " g " +
                                     std::to_string(g) + " thickness " + std::to_string(thickness) + " ior " +
                                     std::to_string(ior);
            const std::string scene = SlabScene(albedo, g, thickness, ior);
            std::map<std::string, std::string> params{{"max_depth", "64"}};
            if (integrator == "vrl" || integrator == "vrl_ms") params["vrl_paths"] = "16";
            if (integrator == "upbp" || integrator == "upbp_ms") params["light_paths"] = "64";
            Film film;
            if (integrator == "vrl_ms" || integrator == "upbp_ms") {
              params["table_photons"] = "1024";
              film = RenderMs(scene, integrator, 16, params, 90, 3, tables.str()).film;
            } else {
              film = Render(scene, integrator, 16, params, 90).film;
            }
            ++renders;
            // Not vacuous: light reaches the camera in every configuration
            // (light tracing cannot connect through glass: behind a
            // dielectric slab it sees only the lit floor beyond, which a few
            // passes may miss).
            if (ior == 1.0 || integrator != "lighttrace") {
              EXPECT_GT(ImageMean(film, kColorLayer, 1).mean, 0.0) << what;
            }
            EXPECT_EQ(film.discarded(), 0) << what;
            const FilmLayout& layout = film.layout();
            for (int l = 0; l < layout.num_layers(); ++l)
              for (int p = 0; p < layout.num_pixels(); ++p) {
                const RGB v = film.Mean(l, p);
                // The table part is a signed estimator of a non-negative
                // field (image-source differences, the finite segment's
                // far end taken by roulette): where it is ~0 its mean, and
                // the colour's that holds it, may dip below zero by their
                // noise, never further.
                RGB floor(0.0);
                if (layout.MsLayer() >= 0 && (l == layout.MsLayer() || l == kColorLayer)) {
                  const RGB var = film.VarianceOfMean(l, p);
                  for (int c = 0; c < 3; ++c) floor[c] = -4.0 * std::sqrt(var[c]) - 1e-12;
                }
                ASSERT_TRUE(v.IsFinite() && v.r >= floor.r && v.g >= floor.g && v.b >= floor.b)
                    << what << " layer " << layout.LayerName(l) << " pixel " << p << ": " << v.r << " " << v.g
                    << " " << v.b;
              }
          }
  EXPECT_EQ(renders, 567);
}

}  // namespace
}  // namespace haze::test
