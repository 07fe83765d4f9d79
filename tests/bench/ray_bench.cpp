// Closest-hit ray rate of haze's Accel against plain Embree on the same
// Cornell-box-like scene and the same camera rays. The ratio of the two
// items_per_second figures is the cost of haze's double-precision wrapper
// (double ray copy, exact user-geometry sphere, hit reconstruction).
#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>

#include <cmath>
#include <vector>

#include "engine/scene/accel.h"
#include "engine/scene/shapes.h"
#include "tests/common/test_shapes.h"

namespace haze {
namespace {

using test::MakeUvSphereMesh;

constexpr int kImageSize = 256;  // 1 << 16 camera rays
constexpr int kRayCount = kImageSize * kImageSize;

// Room [0,2]^3 open at z = 0, walls facing inward, a ceiling light, a tall
// box, an analytic sphere and a tessellated sphere.
std::vector<Shape> CornellScene(bool analytic_sphere) {
  std::vector<Shape> shapes;
  shapes.push_back(MakeRectangle({1, 0, 1}, {0, 0, 2}, {2, 0, 0}));         // floor
  shapes.push_back(MakeRectangle({1, 2, 1}, {2, 0, 0}, {0, 0, 2}));         // ceiling
  shapes.push_back(MakeRectangle({1, 1, 2}, {0, 2, 0}, {2, 0, 0}));         // back
  shapes.push_back(MakeRectangle({0, 1, 1}, {0, 0, 2}, {0, 2, 0}));         // left
  shapes.push_back(MakeRectangle({2, 1, 1}, {0, 2, 0}, {0, 0, 2}));         // right
  shapes.push_back(MakeRectangle({1, 1.99, 1}, {0.5, 0, 0}, {0, 0, 0.5}));  // light
  shapes.push_back(MakeBox({0.3, 0, 1.0}, {0.9, 1.2, 1.6}));
  Shape sphere;
  sphere.type = ShapeType::kSphere;
  sphere.closed = true;
  sphere.center = {1.4, 0.4, 0.8};
  sphere.radius = 0.4;
  if (analytic_sphere) shapes.push_back(sphere);
  shapes.push_back(MakeUvSphereMesh({1.5, 1.3, 1.4}, 0.3, 24, 48));
  return shapes;
}

// Pinhole camera in front of the open side, ~40 degree field of view.
std::vector<Ray> CameraRays() {
  std::vector<Ray> rays;
  rays.reserve(kRayCount);
  const Vec3 eye(1, 1, -2.8);
  const double half = std::tan(20.0 * kPi / 180.0);
  for (int y = 0; y < kImageSize; ++y) {
    for (int x = 0; x < kImageSize; ++x) {
      const double u = (2.0 * (x + 0.5) / kImageSize - 1.0) * half;
      const double v = (1.0 - 2.0 * (y + 0.5) / kImageSize) * half;
      rays.push_back({eye, Normalize({u, v, 1.0})});
    }
  }
  return rays;
}

// Arg 1: the full scene; arg 0: triangles only, where both sides use the
// same Embree geometry and the ratio is haze's wrapper cost alone.
const std::vector<Shape>& Scene(bool analytic_sphere) {
  static const std::vector<Shape> with = CornellScene(true), without = CornellScene(false);
  return analytic_sphere ? with : without;
}

const std::vector<Ray>& Rays() {
  static const std::vector<Ray> rays = CameraRays();
  return rays;
}

// The same geometry built with Embree directly, all in float. The analytic
// sphere uses Embree's own RTC_GEOMETRY_TYPE_SPHERE_POINT (float, not the
// double user geometry haze uses), so this is the plain-Embree best case.
class RawEmbreeScene {
 public:
  explicit RawEmbreeScene(bool analytic_sphere) {
    device_ = rtcNewDevice(nullptr);
    if (device_ == nullptr) return;
    point_support_ = rtcGetDeviceProperty(device_, RTC_DEVICE_PROPERTY_POINT_GEOMETRY_SUPPORTED) != 0;
    scene_ = rtcNewScene(device_);
    rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_MEDIUM);
    const std::vector<Shape>& shapes = Scene(analytic_sphere);
    for (size_t i = 0; i < shapes.size(); ++i) {
      const Shape& s = shapes[i];
      RTCGeometry g;
      if (s.type == ShapeType::kSphere) {
        if (!point_support_) continue;
        g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_SPHERE_POINT);
        auto* v = static_cast<float*>(
            rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), 1));
        v[0] = static_cast<float>(s.center.x);
        v[1] = static_cast<float>(s.center.y);
        v[2] = static_cast<float>(s.center.z);
        v[3] = static_cast<float>(s.radius);
      } else {
        g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
        auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                              3 * sizeof(float), s.positions.size()));
        for (size_t k = 0; k < s.positions.size(); ++k) {
          for (int c = 0; c < 3; ++c) v[3 * k + c] = static_cast<float>(s.positions[k][c]);
        }
        auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
            g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), s.triangles.size()));
        for (size_t k = 0; k < s.triangles.size(); ++k) {
          for (int c = 0; c < 3; ++c) idx[3 * k + c] = s.triangles[k][c];
        }
      }
      rtcCommitGeometry(g);
      rtcAttachGeometryByID(scene_, g, static_cast<unsigned>(i));
      rtcReleaseGeometry(g);
    }
    rtcCommitScene(scene_);
  }
  ~RawEmbreeScene() {
    if (scene_) rtcReleaseScene(scene_);
    if (device_) rtcReleaseDevice(device_);
  }
  RawEmbreeScene(const RawEmbreeScene&) = delete;
  RawEmbreeScene& operator=(const RawEmbreeScene&) = delete;

  RTCScene scene() const { return scene_; }
  bool ok() const { return scene_ != nullptr && point_support_; }

 private:
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
  bool point_support_ = false;
};

void BM_RawEmbreeIntersect(benchmark::State& state) {
  static const RawEmbreeScene with(true), without(false);
  const RawEmbreeScene& raw = state.range(0) ? with : without;
  if (!raw.ok()) {
    state.SkipWithError("embree device or point geometry unavailable");
    return;
  }
  // Float rays prepared up front, as a float renderer would hold them.
  struct FloatRay {
    float o[3], d[3];
  };
  std::vector<FloatRay> rays;
  for (const Ray& r : Rays()) {
    rays.push_back({{static_cast<float>(r.o.x), static_cast<float>(r.o.y), static_cast<float>(r.o.z)},
                    {static_cast<float>(r.d.x), static_cast<float>(r.d.y), static_cast<float>(r.d.z)}});
  }
  int64_t hits = 0;
  for (auto _ : state) {
    for (const FloatRay& r : rays) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      RTCRayHit rh;
      rh.ray.org_x = r.o[0];
      rh.ray.org_y = r.o[1];
      rh.ray.org_z = r.o[2];
      rh.ray.dir_x = r.d[0];
      rh.ray.dir_y = r.d[1];
      rh.ray.dir_z = r.d[2];
      rh.ray.tnear = 0.0f;
      rh.ray.tfar = INFINITY;
      rh.ray.time = 0.0f;
      rh.ray.mask = ~0u;
      rh.ray.id = 0;
      rh.ray.flags = 0;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(raw.scene(), &ctx, &rh);
      hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
      benchmark::DoNotOptimize(rh.ray.tfar);
    }
  }
  state.SetItemsProcessed(state.iterations() * kRayCount);
  state.counters["hit_fraction"] =
      static_cast<double>(hits) / (static_cast<double>(state.iterations()) * kRayCount);
}
BENCHMARK(BM_RawEmbreeIntersect)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

void BM_HazeAccelIntersect(benchmark::State& state) {
  static const Accel with(Scene(true)), without(Scene(false));
  const Accel& accel = state.range(0) ? with : without;
  const std::vector<Ray>& rays = Rays();
  int64_t hits = 0;
  for (auto _ : state) {
    for (const Ray& r : rays) {
      SurfaceHit hit;
      hits += accel.Intersect(r, &hit);
      benchmark::DoNotOptimize(hit);
    }
  }
  state.SetItemsProcessed(state.iterations() * kRayCount);
  state.counters["hit_fraction"] =
      static_cast<double>(hits) / (static_cast<double>(state.iterations()) * kRayCount);
}
BENCHMARK(BM_HazeAccelIntersect)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace haze
