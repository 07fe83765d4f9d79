// Manifold next-event estimation (integrators/common/mnee.h) against closed
// forms for a flat interface: a directional light refracted into a glass
// block (flux conservation, E T cos theta_l / cos theta_p) and a point light
// above it (the irradiance of a point source through a plane, from Snell's
// law in the plane of incidence, solved independently by bisection).
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "engine/core/sampling.h"
#include "engine/scene/lights.h"
#include "engine/scene/materials.h"
#include "integrators/common/mnee.h"
#include "tests/physics/render_helpers.h"

namespace haze::test {
namespace {

constexpr double kIor = 1.45;

// A glass block filling y < 0 (no medium inside: transmittance 1) and one light.
std::string Block(const std::string& light) {
  return R"({"description": "glass block", "camera": {"eye": [0, 5, 5], "target": [0, 0, 0], "fov": 30, "resolution": [1, 1]},
    "materials": [{"name": "glass", "type": "dielectric", "ior": )" +
         std::to_string(kIor) + R"(}],
    "shapes": [{"type": "box", "min": [-50, -50, -50], "max": [50, 0, 50], "material": "glass"}],
    "lights": [)" +
         light + "]}";
}

TEST(Mnee, DirectionalLightThroughAPlaneConservesFlux) {
  for (const double theta_l : {0.0, 0.4, 1.0, 1.4}) {
    const Vec3 travel(std::sin(theta_l), -std::cos(theta_l), 0);
    const auto scene =
        SceneFromJson(Block(R"({"type": "directional", "direction": [)" + std::to_string(travel.x) + ", " +
                            std::to_string(travel.y) + R"(, 0], "irradiance": 2})"));
    const Light& light = scene->lights[0];
    const Vec3 p(0.3, -1.7, 0.2);
    ManifoldLightSample s;
    ASSERT_TRUE(SampleManifoldLight(*scene, light, p, MediumStackAt(*scene, p), &s)) << theta_l;
    const double cos_l = -light.direction.y;  // exact after the scene's normalisation
    const double sin_p = std::sqrt(1 - cos_l * cos_l) / kIor, cos_p = std::sqrt(1 - sin_p * sin_p);
    const double expected = 2.0 * (1 - FresnelDielectric(cos_l, kIor)) * cos_l / cos_p;
    EXPECT_NEAR(s.weight.r, expected, 1e-7 * expected) << "theta_l " << theta_l;
    EXPECT_NEAR(s.wi.y, cos_p, 1e-9);                                           // toward the interface,
    EXPECT_NEAR(s.wi.x, -sin_p * std::copysign(1.0, light.direction.x), 1e-9);  // against the travel
    EXPECT_NEAR(s.x.y, 0.0, 1e-9);
  }
}

TEST(Mnee, PointLightThroughAPlaneMatchesSnellsLawInItsPlaneOfIncidence) {
  const double h = 1.3, intensity = 3;  // light height above the interface
  const auto scene = SceneFromJson(
      Block(R"({"type": "point", "position": [0, )" + std::to_string(h) + R"(, 0], "intensity": 3})"));
  for (const double depth : {0.2, 1.0, 3.0}) {
    for (const double rho : {0.0, 0.5, 2.0, 6.0}) {
      const Vec3 p(rho * 0.6, -depth, -rho * 0.8);
      ManifoldLightSample s;
      ASSERT_TRUE(SampleManifoldLight(*scene, scene->lights[0], p, MediumStackAt(*scene, p), &s))
          << depth << " " << rho;
      // The ray leaving the light at theta1 reaches depth `depth` at radius
      // h tan theta1 + depth tan theta2; the irradiance normal to the ray is
      // T I d omega / dA_perp = T I sin theta1 / (rho cos theta2 d rho / d theta1).
      auto radius = [&](double t1) {
        const double t2 = std::asin(std::sin(t1) / kIor);
        return h * std::tan(t1) + depth * std::tan(t2);
      };
      double lo = 0, hi = 0.5 * kPi - 1e-12;
      for (int i = 0; i < 200; ++i) (radius(0.5 * (lo + hi)) < rho ? lo : hi) = 0.5 * (lo + hi);
      const double t1 = 0.5 * (lo + hi), t2 = std::asin(std::sin(t1) / kIor);
      const double transmit = 1 - FresnelDielectric(std::cos(t1), kIor);
      double expected;
      if (rho == 0) {  // on the axis: sin theta1 / rho -> 1 / (d rho / d theta1)
        const double drho = h + depth / kIor;
        expected = transmit * intensity / (drho * drho);
      } else {
        const double drho = h / (std::cos(t1) * std::cos(t1)) +
                            depth / (std::cos(t2) * std::cos(t2)) * std::cos(t1) / (kIor * std::cos(t2));
        expected = transmit * intensity * std::sin(t1) / (rho * std::cos(t2) * drho);
      }
      // The radiance factor n_p^2 and the Jacobian's reciprocity make the two agree.
      EXPECT_NEAR(s.weight.r, expected, 1e-6 * expected) << "depth " << depth << " rho " << rho;
      EXPECT_LT(s.iterations, 12);
    }
  }
}

TEST(Mnee, NoPathWithoutADielectricFirstOrWithAnOccludedLeg) {
  const Vec3 p(0, -1, 0);
  ManifoldLightSample s;
  // Straight to the light, nothing to refract: plain NEE's case.
  const auto open = SceneFromJson(Block(R"({"type": "point", "position": [0, -20, 0], "intensity": 1})"));
  EXPECT_FALSE(SampleManifoldLight(*open, open->lights[0], p, MediumStackAt(*open, p), &s));
  // A diffuse plate above the block blocks the refracted leg.
  std::string occluded = Block(R"({"type": "point", "position": [0, 3, 0], "intensity": 1})");
  occluded.replace(occluded.find(R"("shapes": [)"), 11,
                   R"("shapes": [{"type": "rectangle", "center": [0, 1, 0], "u": [4, 0, 0], "v": [0, 0, 4],
                     "material": "plate"}, )");
  occluded.replace(occluded.find(R"("materials": [)"), 14,
                   R"("materials": [{"name": "plate", "type": "diffuse", "reflectance": 0.5}, )");
  const auto blocked = SceneFromJson(occluded);
  EXPECT_FALSE(SampleManifoldLight(*blocked, blocked->lights[0], p, MediumStackAt(*blocked, p), &s));
  // From above the block toward a light inside it the roles swap: it works.
  const Vec3 q(0.4, 2, 0);
  const auto inside = SceneFromJson(Block(R"({"type": "point", "position": [0, -1, 0], "intensity": 1})"));
  EXPECT_TRUE(SampleManifoldLight(*inside, inside->lights[0], q, MediumStackAt(*inside, q), &s));
}

}  // namespace
}  // namespace haze::test
