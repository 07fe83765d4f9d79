// Accel::ClosestBoundary against analytic answers (sphere, axis-aligned box)
// and against a brute-force search over every triangle and sphere.
#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <random>
#include <vector>

#include "engine/scene/accel.h"
#include "tests/common/expect_vec.h"
#include "tests/common/test_shapes.h"

namespace haze {
namespace {

using test::ExpectVecNear;
using test::MakeUvSphereMesh;
using test::RandomUnit;

Shape MakeBoxIn(const Vec3& lo, const Vec3& hi, int medium) {
  Shape s = MakeBox(lo, hi);
  s.interior_medium = medium;
  return s;
}

// Closest point of an axis-aligned box's surface: outside, the clamped
// point; inside, x moved onto the nearest face.
Vec3 BoxSurfaceClosest(const Vec3& lo, const Vec3& hi, const Vec3& x) {
  const Vec3 clamped = Max(lo, Min(x, hi));
  if (!(clamped == x)) return clamped;
  Vec3 p = x;
  double best = kInf;
  int axis = 0;
  double value = 0;
  for (int k = 0; k < 3; ++k) {
    if (x[k] - lo[k] < best) best = x[k] - lo[k], axis = k, value = lo[k];
    if (hi[k] - x[k] < best) best = hi[k] - x[k], axis = k, value = hi[k];
  }
  p[axis] = value;
  return p;
}

// Reference closest point on a triangle, computed differently from the
// accel: project onto the plane, keep the projection when it is inside (edge
// tests against the normal), else the nearest of the three clamped edges.
Vec3 ReferenceClosestOnTriangle(const Vec3& x, const Vec3& a, const Vec3& b, const Vec3& c) {
  const auto on_segment = [&x](const Vec3& p, const Vec3& q) {
    const Vec3 pq = q - p;
    const double len2 = LengthSquared(pq);
    if (len2 == 0) return p;
    return p + Clamp(Dot(x - p, pq) / len2, 0.0, 1.0) * pq;
  };
  const Vec3 n = Cross(b - a, c - a);
  const double n2 = LengthSquared(n);
  if (n2 > 0) {
    const Vec3 q = x - (Dot(x - a, n) / n2) * n;
    if (Dot(Cross(b - a, q - a), n) >= 0 && Dot(Cross(c - b, q - b), n) >= 0 &&
        Dot(Cross(a - c, q - c), n) >= 0) {
      return q;
    }
  }
  Vec3 best = on_segment(a, b);
  for (const Vec3& p : {on_segment(b, c), on_segment(c, a)}) {
    if (LengthSquared(p - x) < LengthSquared(best - x)) best = p;
  }
  return best;
}

struct Reference {
  double distance = kInf;
  double second = kInf;  // nearest distance on another shape or a non-adjacent place
  Vec3 p;
  int shape = -1;
};

// Brute force over every shape; second is the best distance of the other
// shapes, to tell when p is unambiguous.
Reference BruteForce(const std::vector<Shape>& shapes, const Vec3& x, int medium) {
  Reference r;
  for (size_t i = 0; i < shapes.size(); ++i) {
    const Shape& s = shapes[i];
    if (medium >= 0 && s.interior_medium != medium) continue;
    double d = kInf;
    Vec3 p;
    if (s.type == ShapeType::kSphere) {
      const Vec3 u = Normalize(x - s.center);
      p = s.center + s.radius * u;
      d = Length(p - x);
    } else {
      for (const auto& t : s.triangles) {
        const Vec3 q = ReferenceClosestOnTriangle(x, s.positions[t[0]], s.positions[t[1]], s.positions[t[2]]);
        const double dq = Length(q - x);
        if (dq < d) d = dq, p = q;
      }
    }
    if (d < r.distance) {
      r.second = r.distance;
      r.distance = d;
      r.p = p;
      r.shape = static_cast<int>(i);
    } else {
      r.second = std::min(r.second, d);
    }
  }
  return r;
}

TEST(BoundaryQueryTest, SphereFromInside) {
  const Vec3 c(0.3, -0.2, 0.7);
  const Accel accel({test::MakeSphereShape(c, 1.5)});
  const Vec3 dir = Normalize({1, 2, -0.5});
  BoundaryPoint b;
  ASSERT_TRUE(accel.ClosestBoundary(c + 0.6 * dir, -1, &b));
  EXPECT_NEAR(b.distance, 0.9, 1e-14);
  ExpectVecNear(b.p, c + 1.5 * dir, 1e-14);
  ExpectVecNear(b.n, dir, 1e-14);  // outward
  EXPECT_EQ(b.shape, 0);
}

TEST(BoundaryQueryTest, SphereFromOutside) {
  const Vec3 c(0.3, -0.2, 0.7);
  const Accel accel({test::MakeSphereShape(c, 1.5)});
  const Vec3 dir = Normalize({-0.3, 0.1, 0.9});
  BoundaryPoint b;
  ASSERT_TRUE(accel.ClosestBoundary(c + 2.5 * dir, -1, &b));
  EXPECT_NEAR(b.distance, 1.0, 1e-14);
  ExpectVecNear(b.p, c + 1.5 * dir, 1e-14);
  ExpectVecNear(b.n, -dir, 1e-14);  // from x toward the surface
  EXPECT_EQ(b.shape, 0);
}

TEST(BoundaryQueryTest, SphereCentreAndSurface) {
  const Vec3 c(0.3, -0.2, 0.7);
  const Accel accel({test::MakeSphereShape(c, 1.5)});
  BoundaryPoint b;
  ASSERT_TRUE(accel.ClosestBoundary(c, -1, &b));
  EXPECT_DOUBLE_EQ(b.distance, 1.5);
  ExpectVecNear(b.p, c + Vec3(0, 0, 1.5), 1e-15);
  ExpectVecNear(b.n, {0, 0, 1}, 0);

  // On the surface, just outside by rounding: the outward normal, not p - x.
  const Vec3 dir = Normalize({2, -1, 1});
  const Vec3 x = c + (1.5 + 1e-15) * dir;
  ASSERT_TRUE(accel.ClosestBoundary(x, -1, &b));
  EXPECT_LT(b.distance, 1e-14);
  ExpectVecNear(b.n, dir, 1e-14);
}

TEST(BoundaryQueryTest, BoxFromInsideNearEachFace) {
  const Vec3 lo(-1, -2, -0.5), hi(2, 1, 1.5);
  const Accel accel({MakeBox(lo, hi)});
  const Vec3 mid = 0.5 * (lo + hi);
  for (int k = 0; k < 3; ++k) {
    for (int side = 0; side < 2; ++side) {
      Vec3 x = mid;
      Vec3 outward;
      outward[k] = side ? 1 : -1;
      x[k] = side ? hi[k] - 0.1 : lo[k] + 0.1;
      Vec3 p = x;
      p[k] = side ? hi[k] : lo[k];
      BoundaryPoint b;
      ASSERT_TRUE(accel.ClosestBoundary(x, -1, &b));
      EXPECT_NEAR(b.distance, 0.1, 1e-14) << k << " " << side;
      ExpectVecNear(b.p, p, 1e-14);
      ExpectVecNear(b.n, outward, 0);  // exactly the face normal
      EXPECT_EQ(b.shape, 0);

      // On the face: the outward normal.
      ASSERT_TRUE(accel.ClosestBoundary(p, -1, &b));
      EXPECT_LT(b.distance, 1e-14);
      ExpectVecNear(b.n, outward, 0);
    }
  }
}

TEST(BoundaryQueryTest, BoxEdgesAndCornersFromBothSides) {
  const Vec3 lo(-1, -2, -0.5), hi(2, 1, 1.5);
  const Accel accel({MakeBox(lo, hi)});
  const std::vector<Vec3> points = {
      {1.9, 0.85, 0.5},      // inside, near the edge x = hi, y = hi (x face nearer)
      {1.83, 0.9, 1.45},     // inside, near the corner hi (z face nearer)
      {-0.95, -1.93, -0.4},  // inside, near the corner lo
      {2.3, 1.4, 0.5},       // outside, beyond the edge x = hi, y = hi
      {2.3, 1.4, 1.7},       // outside, beyond the corner hi
      {-1.2, -2.1, -0.9},    // outside, beyond the corner lo
      {0.5, -2.25, 0.2},     // outside, beyond the face y = lo
      {2.0, 0.3, 1.9},       // outside, above the edge x = hi, z = hi, on the x plane
  };
  for (const Vec3& x : points) {
    const Vec3 p = BoxSurfaceClosest(lo, hi, x);
    BoundaryPoint b;
    ASSERT_TRUE(accel.ClosestBoundary(x, -1, &b));
    EXPECT_NEAR(b.distance, Length(p - x), 1e-14) << x.x << " " << x.y << " " << x.z;
    ExpectVecNear(b.p, p, 1e-14);
    ExpectVecNear(b.n, Normalize(p - x), 1e-14);
  }
}

TEST(BoundaryQueryTest, MediumFilter) {
  // A sphere of medium 0 inside a box of medium 1 inside a box of medium 2.
  const std::vector<Shape> shapes = {test::MakeSphereShape({0, 0, 0}, 0.5, 0),
                                     MakeBoxIn({-1, -1, -1}, {1, 1, 1}, 1),
                                     MakeBoxIn({-3, -3, -3}, {3, 3, 3}, 2)};
  const Accel accel(shapes);
  const Vec3 x(0.7, 0, 0);
  BoundaryPoint b;
  ASSERT_TRUE(accel.ClosestBoundary(x, -1, &b));
  EXPECT_EQ(b.shape, 0);
  EXPECT_NEAR(b.distance, 0.2, 1e-15);
  ASSERT_TRUE(accel.ClosestBoundary(x, 0, &b));
  EXPECT_EQ(b.shape, 0);
  ExpectVecNear(b.n, {-1, 0, 0}, 1e-15);
  ASSERT_TRUE(accel.ClosestBoundary(x, 1, &b));
  EXPECT_EQ(b.shape, 1);
  EXPECT_NEAR(b.distance, 0.3, 1e-15);
  ExpectVecNear(b.p, {1, 0, 0}, 1e-15);
  ASSERT_TRUE(accel.ClosestBoundary(x, 2, &b));
  EXPECT_EQ(b.shape, 2);
  EXPECT_NEAR(b.distance, 2.3, 1e-15);
  ExpectVecNear(b.p, {3, 0, 0}, 1e-15);
  ExpectVecNear(b.n, {1, 0, 0}, 0);
}

TEST(BoundaryQueryTest, NoMatchingShape) {
  BoundaryPoint b;
  EXPECT_FALSE(Accel(std::vector<Shape>{}).ClosestBoundary({0, 0, 0}, -1, &b));
  const Accel accel({test::MakeSphereShape({0, 0, 0}, 1, 0), MakeBoxIn({2, 2, 2}, {3, 3, 3}, 1),
                     MakeBox({5, 5, 5}, {6, 6, 6})});
  EXPECT_FALSE(accel.ClosestBoundary({0, 0, 0}, 2, &b));
  EXPECT_FALSE(accel.ClosestBoundary({0, 0, 0}, 7, &b));
  EXPECT_TRUE(accel.ClosestBoundary({0, 0, 0}, 1, &b));
  EXPECT_EQ(b.shape, 1);
  EXPECT_FALSE(accel.ClosestBoundary({kInf, 0, 0}, -1, &b));
  EXPECT_FALSE(accel.ClosestBoundary({std::nan(""), 0, 0}, -1, &b));
  // Empty shapes are not boundaries.
  Shape empty;
  empty.interior_medium = 3;
  EXPECT_FALSE(Accel({empty, test::MakeSphereShape({0, 0, 0}, 0, 3)}).ClosestBoundary({0, 0, 0}, 3, &b));
}

// A mixed scene (box, analytic sphere, sphere mesh, a loose triangle fan),
// optionally far from the origin where the float BVH is coarse.
std::vector<Shape> MixedScene(const Vec3& offset) {
  std::vector<Shape> shapes;
  shapes.push_back(MakeBoxIn(offset + Vec3(-1, -1, -1), offset + Vec3(1, 0.5, 0.8), 0));
  shapes.push_back(test::MakeSphereShape(offset + Vec3(1.5, 0.3, 0.2), 0.7, 1));
  shapes.push_back(MakeUvSphereMesh(offset + Vec3(-0.6, 1.4, 0.1), 0.65, 12, 24));
  shapes.back().interior_medium = 1;
  Shape fan;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.8, 1.8);
  fan.positions.push_back(offset + Vec3(0.2, 1.6, -1.2));
  for (int i = 0; i < 8; ++i) fan.positions.push_back(offset + Vec3(u(rng), u(rng), u(rng)));
  for (uint32_t i = 1; i < 8; ++i) fan.triangles.push_back({0, i, i + 1});
  shapes.push_back(fan);  // medium -1
  return shapes;
}

// Points uniform in a box around the scene, and points near a surface.
std::vector<Vec3> QueryPoints(const std::vector<Shape>& shapes, const Vec3& offset, int count,
                              uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Vec3> points;
  for (int i = 0; i < count; ++i) {
    if (i % 2 == 0) {
      points.push_back(offset + Vec3(5 * u(rng) - 2.5, 5 * u(rng) - 2.5, 5 * u(rng) - 2.5));
      continue;
    }
    const Shape& s = shapes[rng() % shapes.size()];
    const double h = (2 * u(rng) - 1) * (i % 4 == 1 ? 0.05 : 1e-4);
    if (s.type == ShapeType::kSphere) {
      points.push_back(s.center + (s.radius + h) * RandomUnit(rng));
    } else {
      const auto& t = s.triangles[rng() % s.triangles.size()];
      double b1 = u(rng), b2 = u(rng);
      if (b1 + b2 > 1) b1 = 1 - b1, b2 = 1 - b2;
      const Vec3& a = s.positions[t[0]];
      const Vec3 on = a + b1 * (s.positions[t[1]] - a) + b2 * (s.positions[t[2]] - a);
      points.push_back(on + h * RandomUnit(rng));
    }
  }
  return points;
}

void CheckAgainstBruteForce(const Vec3& offset) {
  const std::vector<Shape> shapes = MixedScene(offset);
  const Accel accel(shapes);
  const std::vector<Vec3> points = QueryPoints(shapes, offset, 2000, 12345);
  const double tol = 1e-12 * (1 + Length(offset));
  int unambiguous = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const Vec3& x = points[i];
    const int medium = static_cast<int>(i % 4) - 1;  // every shape, then media 0, 1 and 2 (none)
    const Reference ref = BruteForce(shapes, x, medium);
    BoundaryPoint b;
    const bool found = accel.ClosestBoundary(x, medium, &b);
    ASSERT_EQ(found, ref.shape >= 0) << i;
    if (!found) continue;
    SCOPED_TRACE(testing::Message() << "point " << i << " medium " << medium);
    ASSERT_NEAR(b.distance, ref.distance, tol);
    EXPECT_NEAR(Length(b.p - x), b.distance, tol);
    EXPECT_NEAR(Length(b.n), 1, 1e-14);
    // The reported point lies on the reported shape.
    EXPECT_NEAR(BruteForce({shapes[b.shape]}, b.p, -1).distance, 0, tol);
    if (b.distance > 1e-9) {
      EXPECT_NEAR(Dot(b.n, b.p - x), b.distance, tol);
    }
    if (ref.second - ref.distance > 1e-6) {
      ++unambiguous;
      EXPECT_EQ(b.shape, ref.shape);
      ExpectVecNear(b.p, ref.p, 1e-9 * (1 + Length(offset)));
    }
  }
  EXPECT_GT(unambiguous, 1000);
}

TEST(BoundaryQueryTest, MatchesBruteForceNearOrigin) { CheckAgainstBruteForce({0, 0, 0}); }

TEST(BoundaryQueryTest, MatchesBruteForceFarFromOrigin) {
  // Floats are ~1e-4 apart here: Embree's culling must not lose the nearest triangle.
  CheckAgainstBruteForce({1000.3, -2000.7, 512.1});
}

TEST(BoundaryQueryTest, ParallelQueriesMatchSerial) {
  const std::vector<Shape> shapes = MixedScene({0, 0, 0});
  const Accel accel(shapes);
  const std::vector<Vec3> points = QueryPoints(shapes, {0, 0, 0}, 4000, 99);
  std::vector<BoundaryPoint> serial(points.size()), parallel(points.size());
  for (size_t i = 0; i < points.size(); ++i) accel.ClosestBoundary(points[i], -1, &serial[i]);
  tbb::parallel_for(size_t{0}, points.size(),
                    [&](size_t i) { accel.ClosestBoundary(points[i], -1, &parallel[i]); });
  for (size_t i = 0; i < points.size(); ++i) {
    EXPECT_EQ(serial[i].shape, parallel[i].shape);
    EXPECT_EQ(serial[i].distance, parallel[i].distance);
    EXPECT_TRUE(serial[i].p == parallel[i].p);
    EXPECT_TRUE(serial[i].n == parallel[i].n);
  }
}

}  // namespace
}  // namespace haze
