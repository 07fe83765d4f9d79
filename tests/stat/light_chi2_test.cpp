// Chi-square tests of area-light sampling (engine/scene/lights.h).
//
// SampleShapeArea draws points uniformly by area; seen from a reference
// point, the direction wi = normalize(p - ref) then has the solid-angle
// density  sum over every surface point x along wi of dist^2 / (|cos_l| A),
// i.e. AreaLightPdf summed over *all* intersections of the ray: a sphere or a
// box is hit twice (front and back) and area sampling produces both. The pdf
// below intersects the ray with the shape analytically and sums.
//
// SampleLight additionally rejects points whose emission does not face ref;
// it is checked sample by sample against AreaLightPdf and AreaLightEmitted,
// and as an estimator of the solid angle the emitting side subtends.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "engine/scene/lights.h"
#include "engine/scene/shapes.h"
#include "tests/stat/chi2.h"

namespace haze::stat {
namespace {

// 3 direction tests, 1 triangle choice, 2 in-triangle tests, 1 sphere acceptance.
constexpr int kNumTests = 7;

Chi2Options Options(const std::string& name, uint64_t seed) {
  Chi2Options opt;
  opt.name = name;
  opt.seed = seed;
  opt.alpha = SidakAlpha(kNumTests);
  return opt;
}

void ExpectPass(const Chi2Result& r) {
  std::cout << r.report;
  EXPECT_TRUE(r.passed) << r.report;
  EXPECT_EQ(r.invalid, 0u);
}

Light AreaLight(const Shape& shape) {
  Light light;
  light.type = LightType::kArea;
  light.shape = 0;
  light.triangle_cdf = BuildTriangleCdf(shape);
  light.area = shape.Area();
  return light;
}

Shape Emissive(Shape s) {
  s.emission = RGB(3.0, 2.0, 0.5);
  return s;
}

Shape Rectangle() {
  // Normal cross(u, v) ~ (-0.24, 0.24, 0.96) / |.|.
  return Emissive(MakeRectangle({0.2, 0.1, 2.0}, {1.2, 0.0, 0.3}, {0.0, 0.8, -0.2}));
}
const Vec3 kRectRef{-0.3, 0.4, 3.6};  // on the front (normal) side

Shape Box() { return Emissive(MakeBox({0.5, -0.4, 1.8}, {1.1, 0.1, 2.4})); }

Shape Sphere() {
  Shape s;
  s.type = ShapeType::kSphere;
  s.closed = true;
  s.center = {0.5, 0.3, 3.0};
  s.radius = 0.8;
  return Emissive(s);
}

struct Hit {
  Vec3 p, n;
};

// Every intersection of the ray o + t d, t > 0, with the shape.
std::vector<Hit> IntersectAll(const Shape& shape, const Vec3& o, const Vec3& d) {
  std::vector<Hit> hits;
  if (shape.type == ShapeType::kSphere) {
    const Vec3 oc = o - shape.center;
    const double b = Dot(oc, d), disc = b * b - (Dot(oc, oc) - shape.radius * shape.radius);
    if (disc < 0) return hits;
    for (double t : {-b - std::sqrt(disc), -b + std::sqrt(disc)}) {
      if (t <= 0) continue;
      const Vec3 p = o + d * t;
      hits.push_back({p, (p - shape.center) / shape.radius});
    }
    return hits;
  }
  for (size_t k = 0; k < shape.triangles.size(); ++k) {  // Moller-Trumbore
    const auto& tri = shape.triangles[k];
    const Vec3 p0 = shape.positions[tri[0]], e1 = shape.positions[tri[1]] - p0,
               e2 = shape.positions[tri[2]] - p0;
    const Vec3 q = Cross(d, e2);
    const double det = Dot(e1, q);
    if (det == 0) continue;
    const Vec3 s = o - p0;
    const double b1 = Dot(s, q) / det;
    const Vec3 r = Cross(s, e1);
    const double b2 = Dot(d, r) / det;
    const double t = Dot(e2, r) / det;
    if (b1 < 0 || b2 < 0 || b1 + b2 > 1 || t <= 0) continue;
    hits.push_back({o + d * t, shape.TriangleNormal(int(k))});
  }
  return hits;
}

double DirectionPdf(const Light& light, const Shape& shape, const Vec3& ref, const Vec3& wi) {
  double pdf = 0;
  for (const Hit& h : IntersectAll(shape, ref, wi)) pdf += AreaLightPdf(light, ref, h.p, h.n);
  return pdf;
}

// Cells around the axis toward the shape: ten cos bands from just outside the
// shape's angular radius to the axis, so the cells resolve the light; the
// rest of the sphere is one band that must stay empty.
SphereBins BinsAround(const Vec3& ref, const Vec3& center, double cos_radius) {
  SphereBins bins;
  bins.frame = Frame(Normalize(center - ref));
  const double c_lo = 1.0 - 1.05 * (1.0 - cos_radius);
  bins.cos_edges = {-1.0};
  for (double c : UniformEdges(c_lo, 1.0, 10)) bins.cos_edges.push_back(c);
  return bins;
}

void TestDirections(const Shape& shape, const Vec3& ref, const std::string& name, uint64_t seed) {
  const Light light = AreaLight(shape);
  Vec3 center;
  double cos_radius = 1.0;
  if (shape.type == ShapeType::kSphere) {
    center = shape.center;
    cos_radius = std::sqrt(1.0 - Sqr(shape.radius) / LengthSquared(center - ref));
  } else {
    // The farthest direction from the axis of a convex mesh is a vertex's.
    for (const Vec3& v : shape.positions) center += v / double(shape.positions.size());
    for (const Vec3& v : shape.positions) {
      cos_radius = std::min(cos_radius, Dot(Normalize(v - ref), Normalize(center - ref)));
    }
  }
  Chi2Options opt = Options(name, seed);
  // 0.1 expected samples per cell is plenty, and the sphere's 1/sqrt
  // singularity at its silhouette makes the 1e-9 default slow to reach.
  opt.quadrature_eps = 1e-7;
  ExpectPass(SphereChi2Test(
      [&](Rng& rng) {
        Vec3 p, n;
        SampleShapeArea(shape, light.triangle_cdf, NextPoint2(rng), &p, &n);
        return std::optional(Normalize(p - ref));
      },
      [&](const Vec3& wi) { return DirectionPdf(light, shape, ref, wi); },
      BinsAround(ref, center, cos_radius), opt));
}

TEST(LightChi2, RectangleDirections) { TestDirections(Rectangle(), kRectRef, "rectangle light", 801); }
TEST(LightChi2, BoxDirections) { TestDirections(Box(), {0, 0, 0}, "box light (two hits per ray)", 802); }
TEST(LightChi2, SphereDirections) {
  TestDirections(Sphere(), {0, 0, 0}, "sphere light (two hits per ray)", 803);
}

// ---- Triangle choice and placement on a mesh ------------------------------------

// Two triangles in the planes z = 0 and z = 1 with areas 0.01 and 0.5.
Shape TwoTriangles() {
  Shape s;
  s.positions = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.2, 0}, {0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
  s.triangles = {{0, 1, 2}, {3, 4, 5}};
  return Emissive(s);
}

TEST(LightChi2, TriangleChoiceFollowsArea) {
  const Shape shape = TwoTriangles();
  const std::vector<double> cdf = BuildTriangleCdf(shape);
  ASSERT_NEAR(shape.TriangleArea(0) / shape.TriangleArea(1), 0.02, 1e-15);
  const double p0 = shape.TriangleArea(0) / shape.Area();
  uint64_t wrong_normal = 0;
  ExpectPass(DiscreteChi2Test(
      [&](Rng& rng) {
        Vec3 p, n;
        SampleShapeArea(shape, cdf, NextPoint2(rng), &p, &n);
        const int tri = p.z < 0.5 ? 0 : 1;
        if (Length(n - shape.TriangleNormal(tri)) > 1e-15) ++wrong_normal;
        return tri;
      },
      {p0, 1.0 - p0}, Options("two triangles, area ratio 1:50", 804)));
  EXPECT_EQ(wrong_normal, 0u);
}

// Uniformity inside one triangle of the mesh: (b1, b2) of the sampled point
// relative to its corners, from draws that landed on that triangle.
void TestInsideTriangle(int tri, int grid, uint64_t samples, uint64_t seed) {
  const Shape shape = TwoTriangles();
  const std::vector<double> cdf = BuildTriangleCdf(shape);
  const auto& t = shape.triangles[size_t(tri)];
  const Vec3 p0 = shape.positions[t[0]], e1 = shape.positions[t[1]] - p0, e2 = shape.positions[t[2]] - p0;
  const double d11 = Dot(e1, e1), d12 = Dot(e1, e2), d22 = Dot(e2, e2), det = d11 * d22 - d12 * d12;
  Chi2Options opt = Options("inside triangle " + std::to_string(tri), seed);
  opt.samples = samples;
  ExpectPass(BarycentricChi2Test(
      [&](Rng& rng) {
        for (;;) {  // rejection: keep the draws that chose this triangle
          Vec3 p, n;
          SampleShapeArea(shape, cdf, NextPoint2(rng), &p, &n);
          if ((p.z < 0.5 ? 0 : 1) != tri) continue;
          const Vec3 v = p - p0;
          const double a = Dot(v, e1), b = Dot(v, e2);
          return std::optional(Point2{(d22 * a - d12 * b) / det, (d11 * b - d12 * a) / det});
        }
      },
      grid, opt));
}

TEST(LightChi2, UniformInsideSmallTriangle) { TestInsideTriangle(0, 10, 200000, 805); }
TEST(LightChi2, UniformInsideLargeTriangle) { TestInsideTriangle(1, 20, 1000000, 806); }

// ---- SampleLight -------------------------------------------------------------------

// Solid angle of a triangle seen from o (Van Oosterom & Strackee 1983).
double TriangleSolidAngle(const Vec3& o, const Vec3& p0, const Vec3& p1, const Vec3& p2) {
  const Vec3 a = p0 - o, b = p1 - o, c = p2 - o;
  const double la = Length(a), lb = Length(b), lc = Length(c);
  const double num = std::abs(Dot(a, Cross(b, c)));
  const double den = la * lb * lc + Dot(a, b) * lc + Dot(a, c) * lb + Dot(b, c) * la;
  return 2.0 * std::atan2(num, den);
}

// Solid angle of the part of the shape that emits toward ref.
double EmittingSolidAngle(const Shape& shape, const Vec3& ref) {
  if (shape.type == ShapeType::kSphere) {
    // Front cap (emit_front) or back cap: either covers the whole disk.
    return 2.0 * kPi * (1.0 - std::sqrt(1.0 - Sqr(shape.radius) / LengthSquared(shape.center - ref)));
  }
  double omega = 0;
  for (size_t k = 0; k < shape.triangles.size(); ++k) {
    const auto& t = shape.triangles[k];
    const Vec3 &p0 = shape.positions[t[0]], &p1 = shape.positions[t[1]], &p2 = shape.positions[t[2]];
    if (AreaLightEmitted(shape, shape.TriangleNormal(int(k)), ref - (p0 + p1 + p2) / 3.0).IsBlack()) continue;
    omega += TriangleSolidAngle(ref, p0, p1, p2);
  }
  return omega;
}

void CheckSampleLight(const Shape& shape, const Vec3& ref, uint64_t seed) {
  const std::vector<Shape> shapes = {shape};
  const Light light = AreaLight(shape);
  constexpr uint64_t kSamples = 200000;
  double sum = 0, sum2 = 0;
  uint64_t accepted = 0;
  for (uint64_t i = 0; i < kSamples; ++i) {
    Rng rng(seed, 0, i);
    const Point2 u = NextPoint2(rng);
    LightSample ls;
    const bool ok = SampleLight(light, shapes, ref, u, &ls);
    Vec3 p, n;
    SampleShapeArea(shape, light.triangle_cdf, u, &p, &n);
    const Vec3 wi = Normalize(p - ref);
    const RGB le = AreaLightEmitted(shape, n, -wi);
    if (!ok) {
      ASSERT_TRUE(le.IsBlack()) << "rejected a sample that emits toward ref";
      continue;
    }
    ++accepted;
    ASSERT_FALSE(le.IsBlack());
    ASSERT_TRUE(ls.p == p && ls.n == n) << "SampleLight does not sample SampleShapeArea's point";
    ASSERT_NEAR(Length(ls.wi - wi), 0.0, 1e-15);
    ASSERT_NEAR(ls.distance, Length(p - ref), 1e-12);
    ASSERT_TRUE(ls.radiance == le);
    ASSERT_EQ(ls.pdf, AreaLightPdf(light, ref, p, n));
    ASSERT_FALSE(ls.delta);
    sum += 1.0 / ls.pdf;
    sum2 += 1.0 / Sqr(ls.pdf);
  }
  // E[accepted / pdf] is the solid angle of the emitting side, an unbiased
  // check that the rejection and the pdf fit together.
  const double mean = sum / kSamples, sigma = std::sqrt((sum2 / kSamples - mean * mean) / kSamples);
  const double omega = EmittingSolidAngle(shape, ref);
  EXPECT_NEAR(mean, omega, 5.0 * sigma + 1e-12) << "accepted " << accepted << " of " << kSamples;
}

TEST(LightSampling, SampleLightMatchesPdfAndEmission) {
  Shape rect = Rectangle();
  CheckSampleLight(rect, kRectRef, 901);  // front side: all accepted
  rect.emit_front = false;
  CheckSampleLight(rect, kRectRef, 902);  // back emitter seen from the front: none
  Shape box = Box();
  CheckSampleLight(box, {0, 0, 0}, 903);
  box.emit_front = false;
  CheckSampleLight(box, {0, 0, 0}, 904);
  Shape sphere = Sphere();
  CheckSampleLight(sphere, {0, 0, 0}, 905);
  sphere.emit_front = false;
  CheckSampleLight(sphere, {0, 0, 0}, 906);
}

TEST(LightChi2, SphereAcceptsVisibleCap) {
  // Points facing ref form a cap of area fraction (1 - R / D) / 2.
  const Shape sphere = Sphere();
  const std::vector<Shape> shapes = {sphere};
  const Light light = AreaLight(sphere);
  const Vec3 ref(0, 0, 0);
  const double fraction = 0.5 * (1.0 - sphere.radius / Length(sphere.center - ref));
  ExpectPass(DiscreteChi2Test(
      [&](Rng& rng) {
        LightSample ls;
        return SampleLight(light, shapes, ref, NextPoint2(rng), &ls) ? 1 : 0;
      },
      {1.0 - fraction, fraction}, Options("sphere light acceptance", 907)));
}

TEST(LightSampling, TriangleCdf) {
  const std::vector<double> cdf = BuildTriangleCdf(TwoTriangles());
  ASSERT_EQ(cdf.size(), 2u);
  EXPECT_NEAR(cdf[0], 0.01 / 0.51, 1e-15);
  EXPECT_EQ(cdf[1], 1.0);
  EXPECT_NEAR(Box().Area(), 2.0 * (0.6 * 0.5 + 0.6 * 0.6 + 0.5 * 0.6), 1e-12);
  EXPECT_NEAR(Sphere().Area(), 4.0 * kPi * 0.64, 1e-12);
}

}  // namespace
}  // namespace haze::stat
