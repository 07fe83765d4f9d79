// Unit tests of engine/core (math, frames, the Philox stream, MIS weights)
// and of the camera (engine/scene/camera.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "engine/core/frame.h"
#include "engine/core/math.h"
#include "engine/core/rng.h"
#include "engine/core/sampling.h"
#include "engine/scene/camera.h"
#include "tests/common/expect_vec.h"

namespace haze {
namespace {

using test::ExpectVecNear;

double AngleBetween(const Vec3& a, const Vec3& b) { return SafeAcos(Dot(Normalize(a), Normalize(b))); }

// ---- Vec3 and friends ------------------------------------------------------------

TEST(Vec3, Arithmetic) {
  const Vec3 a(1, -2, 3), b(-4, 5, 0.5);
  EXPECT_EQ(a + b, Vec3(-3, 3, 3.5));
  EXPECT_EQ(a - b, Vec3(5, -7, 2.5));
  EXPECT_EQ(-a, Vec3(-1, 2, -3));
  EXPECT_EQ(a * 2.0, Vec3(2, -4, 6));
  EXPECT_EQ(2.0 * a, a * 2.0);
  EXPECT_EQ(a / 2.0, Vec3(0.5, -1, 1.5));
  Vec3 c = a;
  c += b;
  EXPECT_EQ(c, a + b);
  c -= b;
  EXPECT_EQ(c, a);
  c *= -1.0;
  EXPECT_EQ(c, -a);
  EXPECT_EQ(a[0], 1);
  EXPECT_EQ(a[1], -2);
  EXPECT_EQ(a[2], 3);
  c[1] = 7;
  EXPECT_EQ(c.y, 7);
  EXPECT_EQ(Min(a, b), Vec3(-4, -2, 0.5));
  EXPECT_EQ(Max(a, b), Vec3(1, 5, 3));
}

TEST(Vec3, DotCrossLength) {
  const Vec3 a(1, -2, 3), b(-4, 5, 0.5);
  EXPECT_EQ(Dot(a, b), -4 - 10 + 1.5);
  // Right-handed: x cross y = z, and the cross product is orthogonal to both.
  EXPECT_EQ(Cross(Vec3(1, 0, 0), Vec3(0, 1, 0)), Vec3(0, 0, 1));
  EXPECT_EQ(Cross(Vec3(0, 1, 0), Vec3(0, 0, 1)), Vec3(1, 0, 0));
  EXPECT_EQ(Cross(a, b), -Cross(b, a));
  EXPECT_NEAR(Dot(Cross(a, b), a), 0, 1e-12);
  EXPECT_NEAR(Dot(Cross(a, b), b), 0, 1e-12);
  EXPECT_NEAR(LengthSquared(Cross(a, b)), LengthSquared(a) * LengthSquared(b) - Sqr(Dot(a, b)), 1e-10);
  EXPECT_EQ(LengthSquared(Vec3(2, 3, 6)), 49);
  EXPECT_EQ(Length(Vec3(2, 3, 6)), 7);
  EXPECT_NEAR(Length(Normalize(a)), 1, 1e-15);
  EXPECT_TRUE(IsFinite(a));
  EXPECT_FALSE(IsFinite(Vec3(0, kInf, 0)));
  EXPECT_FALSE(IsFinite(Vec3(std::nan(""), 0, 0)));
}

TEST(Vec3, ReflectAndFaceForward) {
  const Vec3 n(0, 0, 1);
  ExpectVecNear(Reflect(Normalize(Vec3(1, 0, 1)), n), Normalize(Vec3(-1, 0, 1)), 1e-15);
  const Vec3 w = Normalize(Vec3(0.3, -0.7, 0.2)), m = Normalize(Vec3(0.1, 0.2, 0.9));
  const Vec3 r = Reflect(w, m);
  EXPECT_NEAR(Length(r), 1, 1e-15);
  EXPECT_NEAR(Dot(r, m), Dot(w, m), 1e-15);    // same angle to the normal
  EXPECT_NEAR(Dot(Cross(w, m), r), 0, 1e-15);  // in the plane of incidence
  ExpectVecNear(Reflect(w, -m), r, 1e-15);     // either normal orientation
  EXPECT_EQ(FaceForward(n, Vec3(0, 1, -1)), -n);
  EXPECT_EQ(FaceForward(n, Vec3(0, 1, 1)), n);
}

TEST(Vec3, ScalarHelpers) {
  EXPECT_EQ(Clamp(5, 0, 3), 3);
  EXPECT_EQ(Clamp(-1.0, 0.0, 1.0), 0.0);
  EXPECT_EQ(Clamp(0.5, 0.0, 1.0), 0.5);
  EXPECT_EQ(Sqr(-3.0), 9.0);
  EXPECT_EQ(SafeSqrt(-1e-17), 0.0);
  EXPECT_EQ(SafeSqrt(4.0), 2.0);
  EXPECT_EQ(SafeAcos(1.0 + 1e-15), 0.0);
  EXPECT_NEAR(SafeAcos(-1.0 - 1e-15), kPi, 1e-15);
  Bounds3 b;
  EXPECT_TRUE(b.Empty());
  b.Extend(Vec3(1, 2, 3));
  b.Extend(Vec3(-1, 5, 0));
  EXPECT_FALSE(b.Empty());
  EXPECT_EQ(b.lo, Vec3(-1, 2, 0));
  EXPECT_EQ(b.hi, Vec3(1, 5, 3));
  EXPECT_EQ(b.Diagonal(), Vec3(2, 3, 3));
}

// ---- Frame ------------------------------------------------------------------------

void ExpectOrthonormalFrame(const Vec3& n) {
  SCOPED_TRACE(testing::Message() << "n = (" << n.x << ", " << n.y << ", " << n.z << ")");
  const Frame f(n);
  EXPECT_NEAR(Length(f.s), 1, 1e-14);
  EXPECT_NEAR(Length(f.t), 1, 1e-14);
  EXPECT_NEAR(Dot(f.s, f.t), 0, 1e-14);
  EXPECT_NEAR(Dot(f.s, f.n), 0, 1e-14);
  EXPECT_NEAR(Dot(f.t, f.n), 0, 1e-14);
  ExpectVecNear(Cross(f.s, f.t), f.n, 1e-14);  // right-handed
  ExpectVecNear(f.ToLocal(n), Vec3(0, 0, 1), 1e-14);
  const Vec3 v(0.3, -1.7, 2.2);
  ExpectVecNear(f.ToWorld(f.ToLocal(v)), v, 1e-13);
  ExpectVecNear(f.ToLocal(f.ToWorld(v)), v, 1e-13);
  EXPECT_NEAR(Length(f.ToLocal(v)), Length(v), 1e-13);
}

TEST(Frame, OrthonormalForSpecialNormals) {
  for (const Vec3& n :
       {Vec3(0, 0, 1), Vec3(0, 0, -1), Vec3(1, 0, 0), Vec3(0, -1, 0), Vec3(1, 0, -0.0),
        Normalize(Vec3(1e-9, -1e-9, -1)), Normalize(Vec3(-1e-5, 2e-5, -1)), Normalize(Vec3(1e-12, 0, -1)),
        Normalize(Vec3(0.6, 0, -0.8)), Normalize(Vec3(1, 1e-300, 1e-300))}) {
    ExpectOrthonormalFrame(n);
  }
}

TEST(Frame, OrthonormalForRandomNormals) {
  for (uint64_t i = 0; i < 20000; ++i) {
    Rng rng(11, 0, i);
    const double u0 = rng.Uniform();
    const Vec3 n = SampleUniformSphere({u0, rng.Uniform()});
    ExpectOrthonormalFrame(n);
    if (HasFailure()) break;
  }
  // Densely around the south pole, where the branch-free construction switches sign.
  for (uint64_t i = 0; i < 2000; ++i) {
    Rng rng(12, 0, i);
    const double eps = std::pow(10.0, -16.0 * rng.Uniform());
    const double phi = 2 * kPi * rng.Uniform();
    ExpectOrthonormalFrame(Normalize(Vec3(eps * std::cos(phi), eps * std::sin(phi), -1)));
    if (HasFailure()) break;
  }
  const Frame identity;
  EXPECT_EQ(identity.s, Vec3(1, 0, 0));
  EXPECT_EQ(identity.t, Vec3(0, 1, 0));
  EXPECT_EQ(identity.n, Vec3(0, 0, 1));
}

// ---- Rng --------------------------------------------------------------------------

TEST(Rng, PhiloxKnownAnswers) {
  // Random123 tests/kat_vectors, "philox4x32 10" lines.
  using A4 = std::array<uint32_t, 4>;
  using A2 = std::array<uint32_t, 2>;
  EXPECT_EQ(Philox4x32({0, 0, 0, 0}, A2{0, 0}), (A4{0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8}));
  EXPECT_EQ(Philox4x32({~0u, ~0u, ~0u, ~0u}, A2{~0u, ~0u}),
            (A4{0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd}));
  EXPECT_EQ(Philox4x32({0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344}, A2{0xa4093822, 0x299f31d0}),
            (A4{0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1}));
}

TEST(Rng, DeterministicPerKey) {
  Rng a(42, 7, 123456789), b(42, 7, 123456789);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.NextU64(), b.NextU64());
  // Draws inside one stream differ (the counter advances).
  Rng c(42, 7, 1);
  std::vector<uint64_t> draws;
  for (int i = 0; i < 10000; ++i) draws.push_back(c.NextU64());
  std::sort(draws.begin(), draws.end());
  EXPECT_EQ(std::adjacent_find(draws.begin(), draws.end()), draws.end());
}

// First draws of 1e5 neighbouring keys: no two streams agree, and the mean of
// their first Uniform() is 0.5 within 5 sigma (sigma = sqrt(1/12 / n)).
template <typename MakeRng>
void ExpectIndependentFirstDraws(MakeRng make) {
  constexpr int kKeys = 100000;
  std::vector<uint64_t> first;
  double sum = 0;
  for (int k = 0; k < kKeys; ++k) {
    Rng rng = make(uint64_t(k));
    sum += Rng(rng).Uniform();
    first.push_back(rng.NextU64());
  }
  std::sort(first.begin(), first.end());
  EXPECT_EQ(std::adjacent_find(first.begin(), first.end()), first.end()) << "two keys share a stream";
  EXPECT_NEAR(sum / kKeys, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / kKeys));
}

TEST(Rng, NeighbouringKeysGiveDifferentStreams) {
  ExpectIndependentFirstDraws([](uint64_t k) { return Rng(5, 0, k); });                // pixels
  ExpectIndependentFirstDraws([](uint64_t k) { return Rng(5, k, 17); });               // passes
  ExpectIndependentFirstDraws([](uint64_t k) { return Rng(k, 3, 17); });               // seeds
  ExpectIndependentFirstDraws([](uint64_t k) { return Rng(5, k % 317, k / 317); });    // pass x pixel
  ExpectIndependentFirstDraws([](uint64_t k) { return Rng(5, 9, (k << 32) | 77u); });  // high index bits
  ExpectIndependentFirstDraws([](uint64_t k) { return Rng(k << 32, 0, 0); });          // high seed bits
  ExpectIndependentFirstDraws([](uint64_t k) { return Rng(5, k << 32, 0); });          // high pass bits
}

TEST(Rng, PassAndHighIndexBitsDoNotAlias) {
  // Regression: with the pass mixed into the counter as pass_lo ^ (index_hi * C)
  // and index_hi = (index >> 32) ^ K, (0, 0) and (K*C ^ (1^K)*C, 2^32) shared a stream.
  const uint32_t k = 0x9E3779B9u, c = 0x85EBCA6Bu;
  const uint64_t pass = uint64_t((k * c) ^ ((1u ^ k) * c));
  Rng a(1, 0, 0), b(1, pass, uint64_t(1) << 32);
  EXPECT_NE(a.NextU64(), b.NextU64());
}

TEST(Rng, UniformRange) {
  Rng rng(3, 1, 4);
  double lo = 1, hi = 0, sum = 0;
  constexpr int kN = 1000000;
  for (int i = 0; i < kN; ++i) {
    const double u = rng.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    lo = std::min(lo, u);
    hi = std::max(hi, u);
    sum += u;
  }
  EXPECT_LT(lo, 1e-5);
  EXPECT_GT(hi, 1 - 1e-5);
  EXPECT_NEAR(sum / kN, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / kN));
  // 53 bits: the largest possible value is strictly below 1.
  EXPECT_LT(double(~uint64_t(0) >> 11) * 0x1.0p-53, 1.0);
}

TEST(Rng, UniformIntRange) {
  for (uint32_t n : {1u, 2u, 3u, 7u, 1000u, 0x80000001u}) {
    Rng rng(9, n, 0);
    std::vector<int> hits(std::min<uint32_t>(n, 8), 0);
    for (int i = 0; i < 20000; ++i) {
      const uint32_t v = rng.UniformInt(n);
      ASSERT_LT(v, n);
      if (n <= 8) ++hits[v];
    }
    // Small n: every value occurs with ~20000/n hits (>= 5 sigma margin).
    for (size_t v = 0; v < hits.size(); ++v) {
      const double e = 20000.0 / n;
      EXPECT_NEAR(hits[v], e, 5 * std::sqrt(e) + 1) << "n = " << n << ", v = " << v;
    }
  }
}

// ---- PowerHeuristic ---------------------------------------------------------------

TEST(PowerHeuristic, Basics) {
  EXPECT_DOUBLE_EQ(PowerHeuristic(1, 1), 0.5);
  EXPECT_DOUBLE_EQ(PowerHeuristic(2, 1), 0.8);
  EXPECT_DOUBLE_EQ(PowerHeuristic(1, 2), 0.2);
  EXPECT_EQ(PowerHeuristic(3, 0), 1.0);
  EXPECT_EQ(PowerHeuristic(0, 3), 0.0);
  EXPECT_EQ(PowerHeuristic(0, 0), 0.0);
  EXPECT_EQ(PowerHeuristic(kInf, 5), 1.0);  // a delta strategy takes all the weight
  for (double a : {0.1, 1.0, 7.5, 1e3}) {
    for (double b : {0.2, 3.0, 1e-3}) EXPECT_NEAR(PowerHeuristic(a, b) + PowerHeuristic(b, a), 1.0, 1e-15);
  }
}

// ---- Camera -----------------------------------------------------------------------

Camera MakeCamera(Camera::Type type, int width, int height) {
  Camera cam;
  cam.type = type;
  cam.eye = {1, 2, 3};
  cam.target = {-0.5, 0.2, -1};
  cam.up = {0, 1, 0};
  cam.width = width;
  cam.height = height;
  cam.fov_degrees = 50;
  cam.Finalize();
  return cam;
}

TEST(Camera, CenterRayGoesToTarget) {
  for (auto [w, h] : {std::pair{256, 256}, std::pair{320, 200}}) {
    const Camera cam = MakeCamera(Camera::Type::kPerspective, w, h);
    const Ray ray = cam.GenerateRay(0.5 * w, 0.5 * h);
    EXPECT_EQ(ray.o, cam.eye);
    ExpectVecNear(ray.d, Normalize(cam.target - cam.eye), 1e-14);
    EXPECT_NEAR(Length(ray.d), 1, 1e-14);
  }
}

TEST(Camera, VerticalFov) {
  const Camera cam = MakeCamera(Camera::Type::kPerspective, 320, 200);
  const Vec3 axis = Normalize(cam.target - cam.eye);
  const double half = 0.5 * 50 * kPi / 180;
  const Ray top = cam.GenerateRay(160, 0), bottom = cam.GenerateRay(160, 200);
  EXPECT_NEAR(AngleBetween(top.d, axis), half, 1e-12);
  EXPECT_NEAR(AngleBetween(bottom.d, axis), half, 1e-12);
  // Pixel (0, 0) is top-left: the top ray leans toward up, the left one away from right.
  EXPECT_GT(Dot(top.d, cam.up), Dot(axis, cam.up));
  const Ray left = cam.GenerateRay(0, 100);
  EXPECT_LT(Dot(left.d, Cross(axis, cam.up)), 0);
  // Horizontal extent follows the aspect ratio.
  EXPECT_NEAR(std::tan(AngleBetween(left.d, axis)), std::tan(half) * 320.0 / 200.0, 1e-12);
  // The image is upright: the up vector projects onto the image's up axis.
  EXPECT_GT(Dot(cam.frame.t, cam.up), 0);
  EXPECT_NEAR(Dot(cam.frame.s, cam.up), 0, 1e-14);
}

TEST(Camera, HorizontalFov) {
  Camera cam = MakeCamera(Camera::Type::kPerspective, 320, 200);
  cam.fov_horizontal = true;
  cam.Finalize();
  const Vec3 axis = Normalize(cam.target - cam.eye);
  const double half = 0.5 * 50 * kPi / 180;
  EXPECT_NEAR(AngleBetween(cam.GenerateRay(0, 100).d, axis), half, 1e-12);
  EXPECT_NEAR(AngleBetween(cam.GenerateRay(320, 100).d, axis), half, 1e-12);
  EXPECT_NEAR(std::tan(AngleBetween(cam.GenerateRay(160, 0).d, axis)), std::tan(half) * 200.0 / 320.0, 1e-12);
}

TEST(Camera, OrthographicRaysAreParallel) {
  Camera cam = MakeCamera(Camera::Type::kOrthographic, 320, 200);
  cam.ortho_width = 3;
  cam.Finalize();
  const Vec3 axis = Normalize(cam.target - cam.eye);
  for (auto [x, y] : {std::pair{0.0, 0.0}, std::pair{320.0, 200.0}, std::pair{17.5, 133.25}}) {
    ExpectVecNear(cam.GenerateRay(x, y).d, axis, 1e-14);
  }
  ExpectVecNear(cam.GenerateRay(160, 100).o, cam.eye, 1e-14);
  // The view spans ortho_width across and ortho_width / aspect down.
  EXPECT_NEAR(Length(cam.GenerateRay(320, 100).o - cam.GenerateRay(0, 100).o), 3.0, 1e-12);
  EXPECT_NEAR(Length(cam.GenerateRay(160, 200).o - cam.GenerateRay(160, 0).o), 3.0 * 200 / 320, 1e-12);
  EXPECT_NEAR(Dot(cam.GenerateRay(0, 0).o - cam.eye, axis), 0, 1e-14);  // origins on the eye plane
}

}  // namespace
}  // namespace haze
