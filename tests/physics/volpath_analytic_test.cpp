// Analytic checks of volpath: furnaces, Beer-Lambert through a chromatic
// absorber, closed-form single scattering of a slab, the eta^2 radiance law.
// Tolerances come from the standard error the film estimates (4 sigma).
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "engine/core/sampling.h"
#include "tests/physics/render_helpers.h"

namespace haze::test {
namespace {

std::string FurnaceScene(double reflectance, const std::string& camera_medium) {
  std::string media = R"("media": [{"name": "fog", "sigma_a": 0, "sigma_s": [0.5, 1.0, 2.0], "g": 0.6}],)";
  return std::string(R"({
    "description": "white furnace: closed diffuse sphere emitting 1 inward",
    "camera": {"eye": [0.1, 0.2, 0], "target": [0.3, 0.2, 1], "fov": 90, "resolution": [8, 8]},)") +
         (camera_medium.empty() ? "" : media + R"("camera_medium": "fog",)") + R"(
    "materials": [{"name": "wall", "type": "diffuse", "reflectance": )" +
         std::to_string(reflectance) + R"(}],
    "shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "wall",
                "emission": 1, "emission_side": "back"}]
  })";
}

// L = Le + a L  =>  L = 1 / (1 - a), whatever the camera sees.
TEST(VolPathFurnace, ClosedDiffuseEnclosure) {
  for (double a : {0.0, 0.5, 0.8}) {
    const Rendered r = Render(FurnaceScene(a, ""), "volpath", 64);
    for (int c = 0; c < 3; ++c)
      ExpectAgrees(ImageMean(r.film, kColorLayer, c), 1.0 / (1.0 - a), "furnace a=" + std::to_string(a));
  }
}

// A purely scattering medium filling the furnace changes nothing; chromatic
// sigma_s exercises the spectral MIS of free flights.
TEST(VolPathFurnace, FilledWithScatteringMedium) {
  const double a = 0.5;
  const Rendered r = Render(FurnaceScene(a, "fog"), "volpath", 2048);
  for (int c = 0; c < 3; ++c)
    ExpectAgrees(ImageMean(r.film, kColorLayer, c), 1.0 / (1.0 - a), "medium furnace");
  // Volume events happen (the layers are populated) and all layers add up.
  EXPECT_GT(ImageMean(r.film, r.film.layout().OrderLayer(3), 0).mean, 0.05);
}

TEST(VolPathFurnace, WithoutNextEventEstimation) {
  const Rendered r = Render(FurnaceScene(0.5, "fog"), "volpath", 4096, {{"nee", "false"}});
  for (int c = 0; c < 3; ++c) ExpectAgrees(ImageMean(r.film, kColorLayer, c), 2.0, "furnace, no NEE");
}

// Orthographic view through an index-matched absorbing slab of thickness d
// onto an emitter of radiance 1: L = exp(-sigma_a d) per channel.
TEST(VolPathTransmission, ChromaticAbsorbingSlab) {
  const std::string scene = R"({
    "description": "absorbing slab in front of a unit emitter",
    "camera": {"type": "orthographic", "eye": [0, 0, 5], "target": [0, 0, 0], "extent": 1, "resolution": [8, 8]},
    "media": [{"name": "ink", "sigma_a": [0.5, 1.0, 2.0], "sigma_s": 0}],
    "materials": [{"name": "boundary", "type": "null"}, {"name": "black", "type": "diffuse", "reflectance": 0}],
    "shapes": [
      {"type": "box", "min": [-2, -2, -0.5], "max": [2, 2, 0.5], "material": "boundary", "medium": "ink"},
      {"type": "rectangle", "center": [0, 0, -1], "u": [4, 0, 0], "v": [0, 4, 0], "material": "black",
       "emission": 1}
    ]
  })";
  const Rendered r = Render(scene, "volpath", 256);
  const double sigma[3] = {0.5, 1.0, 2.0};
  for (int c = 0; c < 3; ++c)
    ExpectAgrees(ImageMean(r.film, kColorLayer, c), std::exp(-sigma[c]),
                 "Beer-Lambert channel " + std::to_string(c), 4.0, 0.03);
  // No volume event is possible without scattering: everything is order 0.
  EXPECT_EQ(ImageMean(r.film, r.film.layout().OrderLayer(1), 0).mean, 0.0);
}

// Single scattering of a slab lit by a normally incident directional light
// of irradiance E, seen by an orthographic camera at cosine mu to the normal:
//   reflection:   L1 = s_s p E / (mu s_t (1/mu0 + 1/mu)) (1 - exp(-s_t d (1/mu0 + 1/mu)))
//   transmission: L1 = s_s p E / mu exp(-s_t d/mu) (1 - exp(-s_t d (1/mu0 - 1/mu))) / (s_t (1/mu0 - 1/mu))
// with p the HG phase at the deflection between the light's and the view's travel directions.
std::string SlabScene(double view_angle_deg, bool from_below) {
  const double th = view_angle_deg * kPi / 180.0;
  const double sy = from_below ? -1.0 : 1.0;
  const double ex = 5 * std::sin(th), ey = sy * 5 * std::cos(th);
  return R"({
    "description": "thin slab, single scattering",
    "camera": {"type": "orthographic", "eye": [)" +
         std::to_string(ex) + ", " + std::to_string(ey) +
         R"(, 0], "target": [0, 0, 0], "up": [0, 0, 1], "extent": 0.5, "resolution": [8, 8]},
    "media": [{"name": "haze", "sigma_a": 0.3, "sigma_s": 0.7, "g": 0.4}],
    "materials": [{"name": "boundary", "type": "null"}],
    "shapes": [{"type": "box", "min": [-40, -0.25, -40], "max": [40, 0.25, 40], "material": "boundary",
                "medium": "haze"}],
    "lights": [{"type": "directional", "direction": [0, -1, 0], "irradiance": 2.0}]
  })";
}

TEST(VolPathSingleScattering, SlabReflectionAndTransmission) {
  const double ss = 0.7, st = 1.0, d = 0.5, g = 0.4, E = 2.0, mu0 = 1.0;
  for (bool below : {false, true}) {
    const double angle = 35.0;
    const double mu = std::cos(angle * kPi / 180.0);
    const Rendered r =
        Render(SlabScene(angle, below), "volpath", 512, {{"min_order", "1"}, {"max_order", "1"}});
    // Light travels along -y; the camera ray's reverse direction points to the camera.
    const double th = angle * kPi / 180.0;
    const Vec3 to_camera = Normalize(Vec3(std::sin(th), below ? -std::cos(th) : std::cos(th), 0));
    const double p = HenyeyGreenstein(Dot(Vec3(0, -1, 0), to_camera), g);
    double expected;
    if (!below) {
      const double k = 1 / mu0 + 1 / mu;
      expected = ss * p * E / (mu * st * k) * (1 - std::exp(-st * d * k));
    } else {
      const double k = 1 / mu0 - 1 / mu;
      expected = ss * p * E / mu * std::exp(-st * d / mu) * (1 - std::exp(-st * d * k)) / (st * k);
    }
    ExpectAgrees(ImageMean(r.film, kColorLayer, 1), expected, below ? "transmitted L1" : "reflected L1");
  }
}

// Radiance in glass is eta^2 times that in air (Veach 1997, sec. 5.2): a
// camera inside a clear IOR-1.5 sphere in a unit-radiance enclosure sees 2.25;
// a camera outside sees 1 (Fresnel reflection and refraction both see 1).
TEST(VolPathRefraction, RadianceScalesWithEtaSquared) {
  for (bool inside : {true, false}) {
    const std::string eye = inside ? "[0, 0, 0.2]" : "[0, 0, 2.5]";
    const std::string scene = R"({
      "description": "glass sphere in a unit-radiance enclosure",
      "camera": {"eye": )" + eye +
                              R"(, "target": [0.1, 0.05, -3], "fov": 60, "resolution": [8, 8]},
      "materials": [{"name": "glass", "type": "dielectric", "ior": 1.5},
                    {"name": "wall", "type": "diffuse", "reflectance": 0}],
      "shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "glass"},
                 {"type": "sphere", "center": [0, 0, 0], "radius": 5, "material": "wall",
                  "emission": 1, "emission_side": "back"}]
    })";
    const Rendered r = Render(scene, "volpath", 64);
    ExpectAgrees(ImageMean(r.film, kColorLayer, 0), inside ? 2.25 : 1.0,
                 inside ? "inside glass" : "outside glass", 4.0, 0.02);
  }
}

}  // namespace
}  // namespace haze::test
