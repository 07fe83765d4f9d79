#include "engine/scene/accel.h"

#include <embree3/rtcore.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace haze {

namespace {

// What the callbacks and Intersect() need from a shape. Copied so the accel
// does not depend on the lifetime of the caller's shape vector.
struct ShapeRecord {
  ShapeType type = ShapeType::kMesh;
  Vec3 center;
  double radius = 0;
  std::vector<Vec3> normals;  // meshes: unit geometric normal per triangle, in double
};

// Extends Embree's context with the double-precision ray so that sphere
// callbacks do not see the float-rounded origin/direction. Embree forwards
// the pointer given to rtcIntersect1/rtcOccluded1 to the callbacks untouched.
struct Context {
  RTCIntersectContext ctx;  // must stay first: callbacks cast from it
  const Ray* ray;
  // Exact t of the last accepted sphere hit and the float tfar written with
  // it. While rayhit.tfar still equals tfar_written no triangle has come
  // closer since, and the double limit is used instead of the rounded one.
  double t_best;
  float tfar_written;
};
static_assert(std::is_standard_layout_v<Context>);

// Largest float not above v, so float-side culling never passes t >= tmax.
float FloatAtMost(double v) {
  float f = static_cast<float>(v);
  if (static_cast<double>(f) > v) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  return f;
}

// Roots of |o + t d - c| = r for unit d in ascending order, or false when
// the ray misses. The stable form from Ray Tracing Gems ch. 7: the
// discriminant from the perpendicular offset avoids cancellation for rays
// far from the sphere, and t0 = c / q avoids it for the near root.
bool SphereRoots(const Vec3& o, const Vec3& d, const Vec3& center, double radius, double* t0, double* t1) {
  const Vec3 f = o - center;
  const double b = -Dot(f, d);
  const Vec3 perp = f + b * d;  // f minus its projection on d
  const double disc = radius * radius - LengthSquared(perp);
  if (disc < 0) return false;
  const double c = LengthSquared(f) - radius * radius;
  const double q = b + std::copysign(std::sqrt(disc), b);
  if (q == 0) {  // origin at the center's projection and on the sphere: tangent
    *t0 = *t1 = 0;
    return true;
  }
  const double ta = c / q;
  const double tb = q;
  *t0 = std::min(ta, tb);
  *t1 = std::max(ta, tb);
  return true;
}

// Smallest accepted t: a relative epsilon instead of tnear, so the exact
// root of a ray starting on the sphere (t ~ 0) is never reported.
double SphereTMin(const Ray& ray, double radius) { return 1e-9 * (Length(ray.o) + radius); }

// Nearest root in (tmin, limit), or a negative value.
double NearestSphereT(const Ray& ray, const ShapeRecord& s, double limit) {
  double t0, t1;
  if (!SphereRoots(ray.o, ray.d, s.center, s.radius, &t0, &t1)) return -1;
  const double tmin = SphereTMin(ray, s.radius);
  if (t0 > tmin && t0 < limit) return t0;
  if (t1 > tmin && t1 < limit) return t1;
  return -1;
}

void SphereBounds(const RTCBoundsFunctionArguments* args) {
  const auto* s = static_cast<const ShapeRecord*>(args->geometryUserPtr);
  // Padded so traversal of the float ray never culls a node that the double
  // ray's hit lies in.
  const double m = std::max({std::abs(s->center.x), std::abs(s->center.y), std::abs(s->center.z)});
  const double r = s->radius + 1e-5 * (m + s->radius);
  constexpr float kLow = -std::numeric_limits<float>::infinity();
  constexpr float kHigh = std::numeric_limits<float>::infinity();
  RTCBounds* b = args->bounds_o;
  b->lower_x = std::nextafter(static_cast<float>(s->center.x - r), kLow);
  b->lower_y = std::nextafter(static_cast<float>(s->center.y - r), kLow);
  b->lower_z = std::nextafter(static_cast<float>(s->center.z - r), kLow);
  b->upper_x = std::nextafter(static_cast<float>(s->center.x + r), kHigh);
  b->upper_y = std::nextafter(static_cast<float>(s->center.y + r), kHigh);
  b->upper_z = std::nextafter(static_cast<float>(s->center.z + r), kHigh);
}

void SphereIntersect(const RTCIntersectFunctionNArguments* args) {
  // Only rtcIntersect1 is used, so N is 1 and the SOA layout equals RTCRayHit.
  if (args->N != 1 || args->valid[0] == 0) return;
  auto* ctx = reinterpret_cast<Context*>(args->context);
  auto* rh = reinterpret_cast<RTCRayHit*>(args->rayhit);
  const auto* s = static_cast<const ShapeRecord*>(args->geometryUserPtr);

  const double limit = rh->ray.tfar == ctx->tfar_written ? ctx->t_best : static_cast<double>(rh->ray.tfar);
  const double t = NearestSphereT(*ctx->ray, *s, limit);
  if (t < 0) return;

  const Vec3 n = ctx->ray->At(t) - s->center;
  // Rounded down: a triangle (float t) then wins only when its t <= this t.
  rh->ray.tfar = FloatAtMost(t);
  ctx->t_best = t;
  ctx->tfar_written = rh->ray.tfar;
  rh->hit.Ng_x = static_cast<float>(n.x);
  rh->hit.Ng_y = static_cast<float>(n.y);
  rh->hit.Ng_z = static_cast<float>(n.z);
  rh->hit.u = 0;
  rh->hit.v = 0;
  rh->hit.primID = args->primID;
  rh->hit.geomID = args->geomID;
  rh->hit.instID[0] = args->context->instID[0];
}

void SphereOccluded(const RTCOccludedFunctionNArguments* args) {
  if (args->N != 1 || args->valid[0] == 0) return;
  const auto* ctx = reinterpret_cast<const Context*>(args->context);
  auto* ray = reinterpret_cast<RTCRay*>(args->ray);
  if (ray->tfar < 0) return;  // already occluded
  const auto* s = static_cast<const ShapeRecord*>(args->geometryUserPtr);
  if (NearestSphereT(*ctx->ray, *s, ctx->ray->tmax) >= 0) {
    ray->tfar = -std::numeric_limits<float>::infinity();
  }
}

void ErrorCallback(void* /*user*/, RTCError code, const char* message) {
  spdlog::error("embree error {}: {}", static_cast<int>(code), message ? message : "");
}

}  // namespace

struct Accel::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<ShapeRecord> shapes;  // never resized after construction: user pointers point into it

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }

  void AddMesh(const Shape& shape, unsigned id) {
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), shape.positions.size()));
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), shape.triangles.size()));
    if (v == nullptr || idx == nullptr) {
      rtcReleaseGeometry(geom);
      throw std::runtime_error("embree: cannot allocate buffers for " + shape.name);
    }
    for (size_t i = 0; i < shape.positions.size(); ++i) {
      v[3 * i + 0] = static_cast<float>(shape.positions[i].x);
      v[3 * i + 1] = static_cast<float>(shape.positions[i].y);
      v[3 * i + 2] = static_cast<float>(shape.positions[i].z);
    }
    ShapeRecord& rec = shapes[id];
    rec.normals.resize(shape.triangles.size());
    for (size_t i = 0; i < shape.triangles.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        if (shape.triangles[i][k] >= shape.positions.size()) {
          rtcReleaseGeometry(geom);
          throw std::runtime_error("accel: vertex index out of range in " + shape.name);
        }
        idx[3 * i + k] = shape.triangles[i][k];
      }
      // Degenerate triangles never produce hits; keep their normal finite anyway.
      const Vec3 c = Cross(shape.positions[shape.triangles[i][1]] - shape.positions[shape.triangles[i][0]],
                           shape.positions[shape.triangles[i][2]] - shape.positions[shape.triangles[i][0]]);
      const double len = Length(c);
      rec.normals[i] = len > 0 ? c / len : Vec3(0, 0, 1);
    }
    Attach(geom, id);
  }

  void AddSphere(unsigned id) {
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(geom, 1);
    rtcSetGeometryUserData(geom, &shapes[id]);
    rtcSetGeometryBoundsFunction(geom, SphereBounds, nullptr);
    rtcSetGeometryIntersectFunction(geom, SphereIntersect);
    rtcSetGeometryOccludedFunction(geom, SphereOccluded);
    Attach(geom, id);
  }

  void Attach(RTCGeometry geom, unsigned id) {
    rtcCommitGeometry(geom);
    rtcAttachGeometryByID(scene, geom, id);
    rtcReleaseGeometry(geom);  // the scene holds its own reference
  }
};

Accel::Accel(const std::vector<Shape>& shapes) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.device = rtcNewDevice(nullptr);
  if (m.device == nullptr) {
    throw std::runtime_error("embree: cannot create device (error " +
                             std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))) + ")");
  }
  rtcSetDeviceErrorFunction(m.device, ErrorCallback, nullptr);
  m.scene = rtcNewScene(m.device);
  rtcSetSceneFlags(m.scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(m.scene, RTC_BUILD_QUALITY_MEDIUM);

  m.shapes.resize(shapes.size());
  for (size_t i = 0; i < shapes.size(); ++i) {
    const Shape& s = shapes[i];
    ShapeRecord& rec = m.shapes[i];
    rec.type = s.type;
    const auto id = static_cast<unsigned>(i);
    // Empty shapes are left out; geomIDs are explicit, so the others keep
    // their index.
    if (s.type == ShapeType::kSphere) {
      rec.center = s.center;
      rec.radius = s.radius;
      if (s.radius > 0) m.AddSphere(id);
    } else if (!s.triangles.empty()) {
      m.AddMesh(s, id);
    }
  }
  rtcCommitScene(m.scene);
  if (const RTCError err = rtcGetDeviceError(m.device); err != RTC_ERROR_NONE) {
    throw std::runtime_error("embree: scene build failed (error " + std::to_string(static_cast<int>(err)) +
                             ")");
  }
}

Accel::~Accel() = default;

bool Accel::Intersect(const Ray& ray, SurfaceHit* hit) const {
  if (!(ray.tmax > 0)) return false;  // empty interval; also keeps NaN away from Embree
  Context c;
  rtcInitIntersectContext(&c.ctx);
  c.ray = &ray;
  c.t_best = ray.tmax;

  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(ray.o.x);
  rh.ray.org_y = static_cast<float>(ray.o.y);
  rh.ray.org_z = static_cast<float>(ray.o.z);
  rh.ray.dir_x = static_cast<float>(ray.d.x);
  rh.ray.dir_y = static_cast<float>(ray.d.y);
  rh.ray.dir_z = static_cast<float>(ray.d.z);
  rh.ray.tnear = 0.0f;
  rh.ray.tfar = FloatAtMost(ray.tmax);
  rh.ray.time = 0.0f;
  rh.ray.mask = ~0u;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  c.tfar_written = rh.ray.tfar;

  rtcIntersect1(impl_->scene, &c.ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;

  const ShapeRecord& s = impl_->shapes[rh.hit.geomID];
  if (s.type == ShapeType::kSphere) {
    // The callback that set geomID last also set t_best.
    hit->t = c.t_best;
    hit->n = Normalize(ray.At(hit->t) - s.center);
    hit->p = s.center + s.radius * hit->n;
    hit->prim = 0;
  } else {
    hit->t = static_cast<double>(rh.ray.tfar);
    if (!(hit->t > 0 && hit->t < ray.tmax)) return false;  // Embree's interval is closed
    hit->p = ray.At(hit->t);
    hit->n = s.normals[rh.hit.primID];
    hit->prim = static_cast<int>(rh.hit.primID);
  }
  hit->shape = static_cast<int>(rh.hit.geomID);
  return true;
}

bool Accel::Occluded(const Ray& ray) const {
  if (!(ray.tmax > 0)) return false;
  Context c;
  rtcInitIntersectContext(&c.ctx);
  c.ray = &ray;
  c.t_best = ray.tmax;

  RTCRay r;
  r.org_x = static_cast<float>(ray.o.x);
  r.org_y = static_cast<float>(ray.o.y);
  r.org_z = static_cast<float>(ray.o.z);
  r.dir_x = static_cast<float>(ray.d.x);
  r.dir_y = static_cast<float>(ray.d.y);
  r.dir_z = static_cast<float>(ray.d.z);
  r.tnear = 0.0f;
  r.tfar = FloatAtMost(ray.tmax);
  r.time = 0.0f;
  r.mask = ~0u;
  r.id = 0;
  r.flags = 0;
  c.tfar_written = r.tfar;

  rtcOccluded1(impl_->scene, &c.ctx, &r);
  return r.tfar < 0;
}

}  // namespace haze
