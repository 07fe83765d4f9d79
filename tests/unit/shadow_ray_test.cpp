// Shadow rays between surface points: never occluded by the surfaces they
// join (float triangle hits err by ~1e-6 relative), at any distance and
// incidence; still blocked by what lies between.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/scene/ray.h"
#include "engine/scene/scene.h"

namespace haze {
namespace {

// A floor, a lamp above it and a lamp standing almost edge-on next to it
// (grazing connections), and a sphere: every end type a connection has.
std::unique_ptr<Scene> MakeScene(bool with_occluder) {
  nlohmann::json j = nlohmann::json::parse(R"({
    "description": "shadow rays",
    "camera": {"eye": [0, 3, 9], "target": [0, 0, 0], "fov": 40, "resolution": [4, 4]},
    "materials": [{"name": "white", "type": "diffuse", "reflectance": 0.5}],
    "shapes": [
      {"type": "rectangle", "center": [0, 0, 0], "u": [0, 0, 6], "v": [6, 0, 0], "material": "white"},
      {"type": "rectangle", "center": [0.8, 2.3, 0.5], "u": [1, 0, 0], "v": [0, 0, 1], "material": "white",
       "emission": 1},
      {"type": "rectangle", "center": [3.5, 0.6, 0], "u": [0, 1, 0], "v": [0.02, 0, 4], "material": "white"},
      {"type": "sphere", "center": [-1.5, 1.5, -1], "radius": 0.4, "material": "white"}
    ]
  })");
  if (with_occluder)
    j["shapes"].push_back(
        {{"type", "box"}, {"min", {-4, 1.0, -4}}, {"max", {4, 1.1, 4}}, {"material", "white"}});
  return ParseScene(j, "<shadow ray test>", ".");
}

struct SurfacePoint {
  Vec3 p, n;
};

// Points on shape `shape`'s surface found by casting rays at it from `from`.
// `from` aims at the points center + a u + b v, a and b in [-1, 1].
std::vector<SurfacePoint> PointsOn(const Scene& scene, int shape, const Vec3& from, const Vec3& center,
                                   const Vec3& u, const Vec3& v) {
  std::vector<SurfacePoint> points;
  for (int i = 0; i < 15; ++i) {
    for (int k = 0; k < 15; ++k) {
      const Vec3 target = center + u * ((i - 7) / 7.0) + v * ((k - 7) / 7.0);
      Ray ray{from, Normalize(target - from), kInf};
      SurfaceHit hit;
      if (scene.Intersect(ray, &hit) && hit.shape == shape) points.push_back({hit.p, hit.n});
    }
  }
  return points;
}

TEST(ShadowRay, NeverOccludedByTheSurfacesItJoins) {
  const auto scene = MakeScene(false);
  // Floor points out to its edges (2.99 from the centre, far from the lamps).
  const Vec3 x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);
  const auto floor = PointsOn(*scene, 0, Vec3(0, 8, 0), Vec3(0, 0, 0), x * 2.99, z * 2.99);
  const auto lamp = PointsOn(*scene, 1, Vec3(0.8, 0.5, 0.5), Vec3(0.8, 2.3, 0.5), x * 0.49, z * 0.49);
  const auto side = PointsOn(*scene, 2, Vec3(0, 0.6, 0), Vec3(3.5, 0.6, 0), y * 0.49, z * 1.9);
  const auto ball = PointsOn(*scene, 3, Vec3(-1.5, 0.2, -1), Vec3(-1.5, 1.5, -1), x * 0.35, z * 0.35);
  ASSERT_GT(floor.size(), 200u);
  ASSERT_GT(lamp.size(), 200u);
  ASSERT_GT(side.size(), 200u);
  ASSERT_GT(ball.size(), 100u);
  int rays = 0, occluded = 0;
  const std::vector<SurfacePoint>* target_sets[] = {&lamp, &side, &ball};
  for (int target_shape = 1; target_shape <= 3; ++target_shape) {
    const auto* targets = target_sets[target_shape - 1];
    for (const SurfacePoint& a : floor) {
      for (size_t k = 0; k < targets->size(); k += 7) {
        const SurfacePoint& b = (*targets)[k];
        // A convex shape hides its points from beyond their tangent plane.
        if (targets == &ball && Dot(b.n, a.p - b.p) <= 0) continue;
        // Both directions: shadow rays leave camera and light vertices alike.
        for (const Ray& r : {ShadowRayBetween(a.p, a.n, b.p, b.n), ShadowRayBetween(b.p, b.n, a.p, a.n)}) {
          SurfaceHit hit;
          ++rays;
          // Other shapes may stand in between; the joined ones never may.
          if (scene->Intersect(r, &hit) && (hit.shape == 0 || hit.shape == target_shape)) ++occluded;
        }
      }
    }
  }
  EXPECT_EQ(occluded, 0) << "of " << rays << " shadow rays";
}

TEST(ShadowRay, BlockedByWhatLiesBetween) {
  const auto scene = MakeScene(true);
  const Ray r = ShadowRayBetween(Vec3(-2, 0, -2.9), Vec3(0, 1, 0), Vec3(0.8, 2.3, 0.5), Vec3(0, -1, 0));
  SurfaceHit hit;
  ASSERT_TRUE(scene->Intersect(r, &hit));
  EXPECT_EQ(hit.shape, 4);
}

TEST(ShadowRay, EndsJustShortOfTheTargetSurface) {
  // Aimed at the pulled-back end: the gap along the ray to the target plane
  // is at least the epsilon and grows as 1/cos of the incidence.
  const Vec3 a(-2, 0, -2.9), b(0.8, 2.3, 0.5), nb(0, -1, 0);
  const Ray r = ShadowRayBetween(a, Vec3(0, 1, 0), b, nb);
  const double cos_b = std::abs(Dot(r.d, nb));
  const double gap = (b.y - r.At(r.tmax).y) / cos_b;  // along the ray, to the plane y = 2.3
  EXPECT_GE(gap, SurfaceEpsilon(b) / cos_b);
  EXPECT_LT(gap, 3 * (SurfaceEpsilon(b) + 1e-5 * Length(b - a)) / cos_b);
  EXPECT_GT(r.o.y, 0.0);  // the origin is off the floor, on the lamp's side
  // Medium vertices (zero normal) are not offset at all.
  const Ray m = ShadowRayBetween(Vec3(0, 1, 0), Vec3(), Vec3(0, 2, 0), Vec3());
  EXPECT_EQ(m.o, Vec3(0, 1, 0));
  EXPECT_DOUBLE_EQ(m.tmax, 1.0);
}

}  // namespace
}  // namespace haze
