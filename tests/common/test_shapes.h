// Shapes and vectors the unit tests and benchmarks build by hand (no
// GoogleTest here: the benchmarks include it too).
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

#include "engine/scene/shapes.h"

namespace haze::test {

/// An analytic sphere holding `medium` (-1: none).
inline Shape MakeSphereShape(const Vec3& center, double radius, int medium = -1) {
  Shape s;
  s.type = ShapeType::kSphere;
  s.closed = true;
  s.center = center;
  s.radius = radius;
  s.interior_medium = medium;
  return s;
}

/// Latitude-longitude sphere mesh, wound outward, with 2 * segments *
/// (rings - 1) general (not axis-aligned) triangles; the poles' slivers are
/// left out.
inline Shape MakeUvSphereMesh(const Vec3& center, double radius, int rings, int segments) {
  Shape s;
  s.closed = true;
  for (int i = 0; i <= rings; ++i) {
    const double theta = kPi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double phi = 2 * kPi * j / segments;
      s.positions.push_back(center + radius * Vec3(std::sin(theta) * std::cos(phi), std::cos(theta),
                                                   std::sin(theta) * std::sin(phi)));
    }
  }
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const auto a = static_cast<uint32_t>(i * segments + j);
      const auto b = static_cast<uint32_t>(i * segments + (j + 1) % segments);
      const auto c = static_cast<uint32_t>((i + 1) * segments + j);
      const auto d = static_cast<uint32_t>((i + 1) * segments + (j + 1) % segments);
      if (i > 0) s.triangles.push_back({a, b, c});
      if (i < rings - 1) s.triangles.push_back({b, d, c});
    }
  }
  return s;
}

/// A uniformly distributed unit vector.
inline Vec3 RandomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  for (;;) {
    const Vec3 v(g(rng), g(rng), g(rng));
    if (LengthSquared(v) > 1e-6) return Normalize(v);
  }
}

}  // namespace haze::test
