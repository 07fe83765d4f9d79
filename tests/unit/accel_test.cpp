#include "engine/scene/accel.h"

#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <random>
#include <vector>
#include "tests/common/expect_vec.h"
#include "tests/common/test_shapes.h"

namespace haze {
namespace {

using test::ExpectVecNear;
using test::RandomUnit;

// Random unit direction with dot(d, n) of the requested sign and at least
// min_cos in magnitude (grazing rays make the expected t ill-conditioned).
Vec3 RandomDirection(std::mt19937_64& rng, const Vec3& n, bool along_n, double min_cos = 0.05) {
  for (;;) {
    Vec3 d = RandomUnit(rng);
    if (std::abs(Dot(d, n)) < min_cos) continue;
    if ((Dot(d, n) > 0) != along_n) d = -d;
    return d;
  }
}

// Exit distance from a point inside an axis-aligned box.
double BoxExit(const Vec3& lo, const Vec3& hi, const Vec3& o, const Vec3& d) {
  double t = kInf;
  for (int k = 0; k < 3; ++k) {
    if (d[k] > 0) t = std::min(t, (hi[k] - o[k]) / d[k]);
    if (d[k] < 0) t = std::min(t, (lo[k] - o[k]) / d[k]);
  }
  return t;
}

// Far root of the sphere quadratic for an origin inside, in long double.
double SphereExit(const Vec3& c, double r, const Vec3& o, const Vec3& d) {
  const long double fx = o.x - (long double)c.x, fy = o.y - (long double)c.y, fz = o.z - (long double)c.z;
  const long double b = fx * d.x + fy * d.y + fz * d.z;
  const long double cc = fx * fx + fy * fy + fz * fz - (long double)r * r;
  return static_cast<double>(-b + std::sqrt(b * b - cc));
}

TEST(AccelTest, SphereHitFromOutsideIsExactInDouble) {
  // 0.1 is not a float: a float ray would be off by ~1e-9 here.
  const Accel accel({test::MakeSphereShape({0.1, 0.1, 5}, 1)});
  SurfaceHit hit;
  ASSERT_TRUE(accel.Intersect({{0.1, 0.1, 0.1}, {0, 0, 1}}, &hit));
  EXPECT_NEAR(hit.t, 3.9, 1e-12);
  ExpectVecNear(hit.p, {0.1, 0.1, 4}, 1e-12);
  ExpectVecNear(hit.n, {0, 0, -1}, 1e-12);
  EXPECT_EQ(hit.shape, 0);
  EXPECT_EQ(hit.prim, 0);
}

TEST(AccelTest, SphereHitFromOutsideOblique) {
  const Vec3 c(1.3, -2.7, 3.1);
  const double r = 2.25;
  const Accel accel({test::MakeSphereShape(c, r)});
  std::mt19937_64 rng(1);
  for (int i = 0; i < 200; ++i) {
    const Vec3 m = RandomUnit(rng);
    const Vec3 d = RandomDirection(rng, m, false);
    const Vec3 q = c + r * m;
    const double dist = 7.5;
    SurfaceHit hit;
    ASSERT_TRUE(accel.Intersect({q - dist * d, d}, &hit));
    EXPECT_NEAR(hit.t, dist, 1e-12);
    ExpectVecNear(hit.p, q, 1e-12);
    ExpectVecNear(hit.n, m, 1e-12);
    EXPECT_NEAR(Length(hit.p - c), r, 1e-14);
  }
}

TEST(AccelTest, SphereFromInsideReturnsExitWithOutwardNormal) {
  const Vec3 c(-4, 2, 1);
  const double r = 1.5;
  const Accel accel({test::MakeSphereShape(c, r)});
  SurfaceHit hit;
  ASSERT_TRUE(accel.Intersect({c, {0, 1, 0}}, &hit));
  EXPECT_NEAR(hit.t, r, 1e-12);
  ExpectVecNear(hit.p, c + Vec3(0, r, 0), 1e-12);
  ExpectVecNear(hit.n, {0, 1, 0}, 1e-12);

  std::mt19937_64 rng(2);
  for (int i = 0; i < 200; ++i) {
    const Vec3 m = RandomUnit(rng);
    const Vec3 d = RandomDirection(rng, m, true);
    const Vec3 q = c + r * m;
    const double s = 0.5 * 2 * r * Dot(d, m);  // half the chord: strictly inside
    ASSERT_TRUE(accel.Intersect({q - s * d, d}, &hit));
    EXPECT_NEAR(hit.t, s, 1e-12);
    ExpectVecNear(hit.p, q, 1e-12);
    ExpectVecNear(hit.n, m, 1e-12);
    EXPECT_GT(Dot(hit.n, d), 0);
  }
}

TEST(AccelTest, SphereMisses) {
  const Accel accel({test::MakeSphereShape({0, 0, 0}, 1)});
  SurfaceHit hit;
  EXPECT_FALSE(accel.Intersect({{0, 0, -5}, {0, 0, -1}}, &hit));           // pointing away
  EXPECT_FALSE(accel.Intersect({{0, 1.0001, -5}, {0, 0, 1}}, &hit));       // passes beside
  EXPECT_FALSE(accel.Intersect({{0, 0, 5}, {0, 0, 1}}, &hit));             // sphere behind
  EXPECT_FALSE(accel.Intersect({{3, 0, 0}, Normalize({1, 1, 0})}, &hit));  // diverging
  EXPECT_TRUE(accel.Intersect({{0, 0.9999, -5}, {0, 0, 1}}, &hit));
}

// Leaving a surface point after OffsetRayOrigin: outward rays must not hit the
// shape again, inward (refraction-like) rays must hit the far side.
TEST(AccelTest, SphereRaysLeavingSurface) {
  for (const double scale : {1.0, 1000.0}) {
    const Vec3 c = Vec3(0.3, -0.2, 0.7) * scale;
    const double r = 0.8;
    const Accel accel({test::MakeSphereShape(c, r)});
    std::mt19937_64 rng(3);
    for (int i = 0; i < 2000; ++i) {
      const Vec3 n = RandomUnit(rng);
      const Vec3 p = c + r * n;
      SurfaceHit hit;
      const Vec3 out = RandomDirection(rng, n, true, 1e-3);
      EXPECT_FALSE(accel.Intersect({OffsetRayOrigin(p, n, out), out}, &hit)) << "self-hit leaving outward";
      EXPECT_FALSE(accel.Occluded({OffsetRayOrigin(p, n, out), out}));

      const Vec3 in = RandomDirection(rng, n, false);
      const Vec3 o = OffsetRayOrigin(p, n, in);
      ASSERT_TRUE(accel.Intersect({o, in}, &hit));
      EXPECT_NEAR(hit.t, SphereExit(c, r, o, in), 1e-9);
      EXPECT_GT(hit.t, r * std::abs(Dot(in, n)));  // far side, not the origin
      EXPECT_GT(Dot(hit.n, in), 0);
      EXPECT_NEAR(Length(hit.p - c), r, 1e-12 * scale);

      // Internal reflection at the exit point stays inside and hits again.
      const Vec3 refl = Reflect(-in, hit.n);
      const Vec3 o2 = OffsetRayOrigin(hit.p, hit.n, refl);
      SurfaceHit hit2;
      ASSERT_TRUE(accel.Intersect({o2, refl}, &hit2));
      EXPECT_NEAR(hit2.t, SphereExit(c, r, o2, refl), 1e-9);
    }
  }
}

TEST(AccelTest, BoxHitHasExactOutwardNormal) {
  const Accel accel({MakeBox({-1, -2, -3}, {1, 2, 3})});
  SurfaceHit hit;
  ASSERT_TRUE(accel.Intersect({{-5, 0.1, 0.2}, {1, 0, 0}}, &hit));
  EXPECT_NEAR(hit.t, 4, 1e-6);
  EXPECT_EQ(hit.n, Vec3(-1, 0, 0));
  EXPECT_EQ(hit.p.y, 0.1);  // recomputed from the double ray
  EXPECT_EQ(hit.shape, 0);
  EXPECT_GE(hit.prim, 0);
  EXPECT_LT(hit.prim, 12);

  // From inside: exit face, normal still outward.
  ASSERT_TRUE(accel.Intersect({{0, 0, 0}, {0, 0, -1}}, &hit));
  EXPECT_NEAR(hit.t, 3, 1e-6);
  EXPECT_EQ(hit.n, Vec3(0, 0, -1));

  // Every face from outside: normal opposes the ray.
  const Vec3 dirs[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (const Vec3& d : dirs) {
    ASSERT_TRUE(accel.Intersect({Vec3(0.01, 0.02, 0.03) - 10 * d, d}, &hit));
    EXPECT_EQ(hit.n, -d);
  }
}

TEST(AccelTest, BoxRaysLeavingSurface) {
  const Vec3 lo(-0.5, 0.25, 1), hi(1.5, 1.25, 2.5);
  const Accel accel({MakeBox(lo, hi)});
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u01(0.02, 0.98);  // away from edges
  for (int i = 0; i < 2000; ++i) {
    const int axis = i % 3;
    const bool high = (i / 3) % 2;
    Vec3 p, n;
    for (int k = 0; k < 3; ++k) p[k] = lo[k] + u01(rng) * (hi[k] - lo[k]);
    p[axis] = high ? hi[axis] : lo[axis];
    n[axis] = high ? 1 : -1;

    SurfaceHit hit;
    const Vec3 out = RandomDirection(rng, n, true, 1e-3);
    EXPECT_FALSE(accel.Intersect({OffsetRayOrigin(p, n, out), out}, &hit)) << "self-hit leaving outward";
    EXPECT_FALSE(accel.Occluded({OffsetRayOrigin(p, n, out), out}));

    const Vec3 in = RandomDirection(rng, n, false);
    const Vec3 o = OffsetRayOrigin(p, n, in);
    ASSERT_TRUE(accel.Intersect({o, in}, &hit));
    EXPECT_NEAR(hit.t, BoxExit(lo, hi, o, in), 1e-5);
    EXPECT_GT(Dot(hit.n, in), 0);
    EXPECT_NE(hit.n, n);  // never the face just left
  }
}

TEST(AccelTest, TriangleHitsFromFarAwayLieOnTheFace) {
  // Embree's float t from a ray origin 1e3 or 1e4 away is off by ~1e-4..1e-3,
  // more than the offset of the ray continuing from the hit: it would meet
  // the same face again (a camera far away then lost half the light behind
  // index-matched boundaries). Hits are on the face's plane in double.
  const Vec3 lo(-10, -12, -10), hi(10, 0, 10);
  const Accel accel({MakeBox(lo, hi)});
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (const double distance : {1e3, 1e4}) {
    for (int i = 0; i < 500; ++i) {
      const Vec3 target(5 * u(rng), 0, 5 * u(rng));
      const Vec3 d = Normalize(Vec3(0.3 * u(rng), -1, 0.3 * u(rng)));
      SurfaceHit hit;
      ASSERT_TRUE(accel.Intersect({target - d * distance, d}, &hit));
      EXPECT_NEAR(hit.p.y, 0, 1e-9 * distance);
      // The ray continuing into the box meets the bottom, not the top again.
      ASSERT_TRUE(accel.Intersect({hit.p + d * SurfaceEpsilon(hit.p), d}, &hit));
      EXPECT_EQ(hit.n, Vec3(0, -1, 0)) << "distance " << distance;
    }
  }
}
TEST(AccelTest, TmaxIsRespected) {
  const Accel accel({test::MakeSphereShape({0, 0, 10}, 1), MakeBox({-1, -1, -11}, {1, 1, -9})});
  SurfaceHit hit;
  EXPECT_FALSE(accel.Intersect({{0, 0, 0}, {0, 0, 1}, 8.999}, &hit));
  EXPECT_FALSE(accel.Occluded({{0, 0, 0}, {0, 0, 1}, 8.999}));
  ASSERT_TRUE(accel.Intersect({{0, 0, 0}, {0, 0, 1}, 9.001}, &hit));
  EXPECT_EQ(hit.shape, 0);
  EXPECT_TRUE(accel.Occluded({{0, 0, 0}, {0, 0, 1}, 9.001}));

  EXPECT_FALSE(accel.Intersect({{0, 0, 0}, {0, 0, -1}, 8.999}, &hit));
  EXPECT_FALSE(accel.Occluded({{0, 0, 0}, {0, 0, -1}, 8.999}));
  ASSERT_TRUE(accel.Intersect({{0, 0, 0}, {0, 0, -1}, 9.001}, &hit));
  EXPECT_EQ(hit.shape, 1);
  EXPECT_TRUE(accel.Occluded({{0, 0, 0}, {0, 0, -1}, 9.001}));

  // Default tmax is infinite.
  EXPECT_TRUE(accel.Intersect({{0, 0, 0}, {0, 0, 1}}, &hit));
  EXPECT_NEAR(hit.t, 9, 1e-12);
  EXPECT_FALSE(accel.Intersect({{0, 0, 0}, {0, 0, 1}, 0.0}, &hit));
  EXPECT_FALSE(accel.Occluded({{0, 0, 0}, {0, 0, 1}, -1.0}));
}

TEST(AccelTest, Occluded) {
  const Accel accel({test::MakeSphereShape({0, 0, 0}, 1), MakeRectangle({0, 0, 5}, {2, 0, 0}, {0, 2, 0})});
  EXPECT_TRUE(accel.Occluded({{0, 0, -5}, {0, 0, 1}}));
  EXPECT_TRUE(accel.Occluded({{0, 0, 0}, {0, 0, 1}, 0.5 + 0.999}));  // exit of the sphere from inside
  EXPECT_FALSE(accel.Occluded({{0, 0, 0}, {0, 0, 1}, 0.999}));
  EXPECT_FALSE(accel.Occluded({{0, 0, -5}, {0, 0, -1}}));
  EXPECT_TRUE(accel.Occluded({{0.5, 0.5, 2}, {0, 0, 1}}));  // rectangle
  EXPECT_FALSE(accel.Occluded({{0.5, 0.5, 2}, {0, 0, 1}, 2.9}));
  EXPECT_FALSE(accel.Occluded({{1.5, 1.5, 2}, {0, 0, 1}}));  // beside both
  EXPECT_FALSE(accel.Occluded({{0, 0, 1.5}, {0, 1, 0}}));
}

TEST(AccelTest, NearestHitAcrossShapesAndGeomIds) {
  Shape empty;  // no triangles: skipped, but later shapes keep their index
  const Accel accel({empty, test::MakeSphereShape({0, 0, 0}, 1), MakeBox({-3, -3, -3}, {3, 3, 3}),
                     MakeRectangle({0, 0, 2}, {1, 0, 0}, {0, 1, 0})});
  SurfaceHit hit;
  ASSERT_TRUE(accel.Intersect({{0, 0, -10}, {0, 0, 1}}, &hit));
  EXPECT_EQ(hit.shape, 2);
  EXPECT_NEAR(hit.t, 7, 1e-6);
  EXPECT_EQ(hit.n, Vec3(0, 0, -1));
  ASSERT_TRUE(accel.Intersect({{0, 0, -2}, {0, 0, 1}}, &hit));
  EXPECT_EQ(hit.shape, 1);
  EXPECT_NEAR(hit.t, 1, 1e-12);
  ASSERT_TRUE(accel.Intersect({{0, 0, 0}, {0, 0, 1}}, &hit));  // sphere exit first
  EXPECT_EQ(hit.shape, 1);
  ASSERT_TRUE(accel.Intersect({{0, 0, 1.5}, {0, 0, 1}}, &hit));
  EXPECT_EQ(hit.shape, 3);
  EXPECT_EQ(hit.n, Vec3(0, 0, 1));  // the rectangle's modelled normal, not face-forwarded
  ASSERT_TRUE(accel.Intersect({{0, 0, 2.5}, {0, 0, 1}}, &hit));
  EXPECT_EQ(hit.shape, 2);
  EXPECT_EQ(hit.n, Vec3(0, 0, 1));
  // A sphere hit closer than a triangle by less than a float ulp of t.
  const Accel tight(
      {MakeRectangle({0, 0, 3}, {4, 0, 0}, {0, 4, 0}), test::MakeSphereShape({0, 0, 5 - 1e-9}, 2)});
  ASSERT_TRUE(tight.Intersect({{0, 0, 0}, {0, 0, 1}}, &hit));
  EXPECT_EQ(hit.shape, 1);
  EXPECT_NEAR(hit.t, 3 - 1e-9, 1e-13);
}

TEST(AccelTest, ShapeSetsSeeOnlyTheirShapes) {
  // A pass-through sphere (an index-matched boundary) between two blocking
  // rectangles, and a blocking sphere: each set sees its own shapes, with
  // the shapes' own indices; a set with no shape sees nothing.
  const std::vector<Shape> shapes = {
      MakeRectangle({0, 0, 5}, {2, 0, 0}, {0, 2, 0}), test::MakeSphereShape({0, 0, 0}, 1),
      MakeRectangle({0, 0, -5}, {2, 0, 0}, {0, 2, 0}), test::MakeSphereShape({4, 0, 0}, 1)};
  const Accel accel(shapes, {false, true, false, false});
  const Ray up{{0, 0, -3}, {0, 0, 1}};
  SurfaceHit hit;
  ASSERT_TRUE(accel.Intersect(up, &hit));
  EXPECT_EQ(hit.shape, 1);
  ASSERT_TRUE(accel.Intersect(up, &hit, kPassThroughShapes));
  EXPECT_EQ(hit.shape, 1);
  EXPECT_NEAR(hit.t, 2, 1e-12);
  ASSERT_TRUE(accel.Intersect(up, &hit, kBlockingShapes));
  EXPECT_EQ(hit.shape, 0);
  EXPECT_NEAR(hit.t, 8, 1e-6);
  EXPECT_TRUE(accel.Occluded({{0, 0, -3}, {0, 0, 1}, 3}, kPassThroughShapes));
  EXPECT_FALSE(accel.Occluded({{0, 0, -3}, {0, 0, 1}, 3}, kBlockingShapes));
  EXPECT_TRUE(accel.Occluded({{4, 0, -3}, {0, 0, 1}, 3}, kBlockingShapes));  // the blocking sphere
  EXPECT_FALSE(accel.Occluded({{4, 0, -3}, {0, 0, 1}, 3}, kPassThroughShapes));
  const Accel blocking_only(shapes);
  EXPECT_FALSE(blocking_only.Intersect(up, &hit, kPassThroughShapes));
  ASSERT_TRUE(blocking_only.Intersect(up, &hit, kBlockingShapes));
  EXPECT_EQ(hit.shape, 1);
}

TEST(AccelTest, EmptyScene) {
  const Accel accel(std::vector<Shape>{});
  SurfaceHit hit;
  EXPECT_FALSE(accel.Intersect({{0, 0, 0}, {0, 0, 1}}, &hit));
  EXPECT_FALSE(accel.Occluded({{0, 0, 0}, {0, 0, 1}}));
}

TEST(AccelTest, ParallelQueriesMatchSerial) {
  std::vector<Shape> shapes;
  for (int i = 0; i < 8; ++i) shapes.push_back(test::MakeSphereShape({i - 3.5, 0.3 * i, 0}, 0.4));
  for (int i = 0; i < 8; ++i) {
    shapes.push_back(MakeBox({i - 3.9, 1.5, -0.4}, {i - 3.1, 2.3, 0.4}));
  }
  shapes.push_back(MakeBox({-10, -10, -10}, {10, 10, 10}));
  const Accel accel(shapes);

  constexpr int kRays = 200000;
  std::vector<Ray> rays(kRays);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-5, 5);
  // Half the rays unbounded, half with a tmax that often stops short of a wall.
  for (int i = 0; i < kRays; ++i) {
    rays[i] = {{u(rng), u(rng), u(rng)}, RandomUnit(rng), i % 2 ? kInf : (u(rng) + 5) * 2};
  }

  std::vector<SurfaceHit> serial(kRays), parallel(kRays);
  std::vector<char> serial_occ(kRays), parallel_occ(kRays);
  for (int i = 0; i < kRays; ++i) {
    accel.Intersect(rays[i], &serial[i]);
    serial_occ[i] = accel.Occluded(rays[i]);
  }
  tbb::parallel_for(0, kRays, [&](int i) {
    accel.Intersect(rays[i], &parallel[i]);
    parallel_occ[i] = accel.Occluded(rays[i]);
  });
  int hits = 0, mismatches = 0;
  for (int i = 0; i < kRays; ++i) {
    const bool same = serial[i].shape == parallel[i].shape && serial[i].prim == parallel[i].prim &&
                      serial[i].t == parallel[i].t && serial[i].p == parallel[i].p &&
                      serial[i].n == parallel[i].n && serial_occ[i] == parallel_occ[i];
    mismatches += !same;
    hits += serial[i].shape >= 0;
    // Occluded agrees with Intersect.
    EXPECT_EQ(serial_occ[i] != 0, serial[i].shape >= 0) << "ray " << i;
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_GT(hits, kRays / 2);
}

}  // namespace
}  // namespace haze
