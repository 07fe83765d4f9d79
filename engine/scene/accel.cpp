#include "engine/scene/accel.h"

#include <embree3/rtcore.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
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
  unsigned set = kBlockingShapes;  // or kPassThroughShapes
  int interior_medium = -1;
  Vec3 center;
  double radius = 0;
  std::vector<Vec3> normals;  // meshes: unit geometric normal per triangle, in double
  // Meshes: the double vertices and triangles, for ClosestBoundary (Embree
  // only holds float copies).
  std::vector<Vec3> positions;
  std::vector<std::array<uint32_t, 3>> triangles;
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

// Smallest float not below v.
float FloatAtLeast(double v) {
  float f = static_cast<float>(v);
  if (static_cast<double>(f) < v) f = std::nextafter(f, std::numeric_limits<float>::infinity());
  return f;
}

// Closest point to x on the triangle abc by its Voronoi regions (vertex,
// edge, face), from the signs of the projections of x onto the edges and of
// the barycentric areas. *face is set when the point is inside the face, so
// that x - point is along the triangle's normal. Degenerate (collinear)
// triangles end in an edge or vertex region.
Vec3 ClosestPointOnTriangle(const Vec3& x, const Vec3& a, const Vec3& b, const Vec3& c, bool* face) {
  *face = false;
  const Vec3 ab = b - a;
  const Vec3 ac = c - a;
  const Vec3 ax = x - a;
  const double a_ab = Dot(ab, ax);
  const double a_ac = Dot(ac, ax);
  if (a_ab <= 0 && a_ac <= 0) return a;

  const Vec3 bx = x - b;
  const double b_ab = Dot(ab, bx);
  const double b_ac = Dot(ac, bx);
  if (b_ab >= 0 && b_ac <= b_ab) return b;

  // Unnormalized barycentric weight of c; <= 0 puts x beyond edge ab.
  const double wc = a_ab * b_ac - b_ab * a_ac;
  if (wc <= 0 && a_ab >= 0 && b_ab <= 0) return a + (a_ab / (a_ab - b_ab)) * ab;

  const Vec3 cx = x - c;
  const double c_ab = Dot(ab, cx);
  const double c_ac = Dot(ac, cx);
  if (c_ac >= 0 && c_ab <= c_ac) return c;

  const double wb = c_ab * a_ac - a_ab * c_ac;  // weight of b; <= 0: beyond edge ac
  if (wb <= 0 && a_ac >= 0 && c_ac <= 0) return a + (a_ac / (a_ac - c_ac)) * ac;

  const double wa = b_ab * c_ac - c_ab * b_ac;  // weight of a; <= 0: beyond edge bc
  const double along_b = b_ac - b_ab;           // projection of x - b on bc, from b
  const double along_c = c_ab - c_ac;           // projection of x - c on cb, from c
  if (wa <= 0 && along_b >= 0 && along_c >= 0) return b + (along_b / (along_b + along_c)) * (c - b);

  const double sum = wa + wb + wc;
  if (!(sum > 0)) {  // collinear corner cases the tests above let through: nearest of the edges
    const auto on_segment = [&x](const Vec3& p, const Vec3& q) {
      const Vec3 pq = q - p;
      const double len2 = LengthSquared(pq);
      return len2 > 0 ? p + Clamp(Dot(x - p, pq) / len2, 0.0, 1.0) * pq : p;
    };
    const Vec3 candidates[3] = {on_segment(a, b), on_segment(b, c), on_segment(c, a)};
    Vec3 best = candidates[0];
    for (const Vec3& p : candidates) {
      if (LengthSquared(p - x) < LengthSquared(best - x)) best = p;
    }
    return best;
  }
  *face = true;
  return a + (wb / sum) * ab + (wc / sum) * ac;
}

// What the point-query callback reads and the best triangle found so far.
struct BoundaryQuery {
  const ShapeRecord* shapes;
  Vec3 x;      // the exact query point
  int medium;  // < 0: every mesh
  // Added to a distance before it becomes Embree's float query radius: the
  // float rounding of x and of the vertices the BVH bounds are built from.
  double slack;
  double best_d2;  // squared distance to beat (the nearest sphere's, or inf)
  Vec3 best_p;
  unsigned best_geom = RTC_INVALID_GEOMETRY_ID;
  unsigned best_prim = 0;
  bool best_face = false;
};

// Embree culls BVH nodes farther than the float radius from the float query
// point; padded so that no node holding a triangle nearer than d is culled.
float QueryRadius(double d, double slack) { return FloatAtLeast(d * (1 + 1e-5) + slack); }

bool BoundaryQueryTriangle(RTCPointQueryFunctionArguments* args) {
  auto* q = static_cast<BoundaryQuery*>(args->userPtr);
  const ShapeRecord& s = q->shapes[args->geomID];
  if (s.type != ShapeType::kMesh) return false;  // spheres are measured analytically
  if (q->medium >= 0 && s.interior_medium != q->medium) return false;
  const std::array<uint32_t, 3>& t = s.triangles[args->primID];
  bool face;
  const Vec3 p = ClosestPointOnTriangle(q->x, s.positions[t[0]], s.positions[t[1]], s.positions[t[2]], &face);
  const double d2 = LengthSquared(p - q->x);
  if (!(d2 < q->best_d2)) return false;
  q->best_d2 = d2;
  q->best_p = p;
  q->best_geom = args->geomID;
  q->best_prim = args->primID;
  q->best_face = face;
  const float radius = QueryRadius(std::sqrt(d2), q->slack);
  if (!(radius < args->query->radius)) return false;
  args->query->radius = radius;
  return true;
}

void ErrorCallback(void* /*user*/, RTCError code, const char* message) {
  spdlog::error("embree error {}: {}", static_cast<int>(code), message ? message : "");
}

}  // namespace

struct Accel::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;  // every shape
  // The blocking shapes and the pass-through ones apart, sharing the
  // geometries (Embree's ray masks are tested only after a primitive's hit,
  // so they would not spare the blocking triangles' tests). Null where a
  // set is empty; `scene` itself where it holds every shape.
  RTCScene blocking = nullptr, pass_through = nullptr;
  // During construction: the geometries made so far, with our reference.
  std::vector<std::pair<RTCGeometry, unsigned>> geometries;
  std::vector<ShapeRecord> shapes;  // never resized after construction: user pointers point into it
  std::vector<unsigned> spheres;    // the spheres in the scene (radius > 0), for ClosestBoundary
  bool any_mesh = false;            // a non-empty mesh is in the scene
  bool any_blocking = false;        // a non-empty blocking shape is in the scene
  bool any_pass_through = false;    // a non-empty pass-through shape is in the scene
  std::vector<uint8_t> mesh_media;  // mesh_media[m] != 0: a mesh in the scene has interior_medium m
  double extent = 0;                // largest |coordinate| of the geometry

  bool HasMesh(int medium) const {
    if (medium < 0) return any_mesh;
    return static_cast<size_t>(medium) < mesh_media.size() && mesh_media[medium] != 0;
  }

  ~Impl() {
    for (const auto& g : geometries) rtcReleaseGeometry(g.first);  // a constructor that threw
    if (blocking && blocking != scene) rtcReleaseScene(blocking);
    if (pass_through && pass_through != scene) rtcReleaseScene(pass_through);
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
    rec.positions = shape.positions;
    rec.triangles = shape.triangles;
    for (const Vec3& p : shape.positions) {
      extent = std::max({extent, std::abs(p.x), std::abs(p.y), std::abs(p.z)});
    }
    any_mesh = true;
    if (shape.interior_medium >= 0) {
      const auto m = static_cast<size_t>(shape.interior_medium);
      if (mesh_media.size() <= m) mesh_media.resize(m + 1, 0);
      mesh_media[m] = 1;
    }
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
    const ShapeRecord& s = shapes[id];
    extent = std::max(
        extent, std::max({std::abs(s.center.x), std::abs(s.center.y), std::abs(s.center.z)}) + s.radius);
    spheres.push_back(id);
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
    (shapes[id].set == kPassThroughShapes ? any_pass_through : any_blocking) = true;
    geometries.push_back({geom, id});  // attached to the set's scene once both sets are known
  }

  RTCScene NewScene() const {
    RTCScene s = rtcNewScene(device);
    rtcSetSceneFlags(s, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(s, RTC_BUILD_QUALITY_MEDIUM);
    return s;
  }

  // The set scenes, then every geometry's reference handed to the scenes.
  void CommitScenes() {
    rtcCommitScene(scene);
    const bool split = any_blocking && any_pass_through;
    blocking = any_blocking ? (split ? NewScene() : scene) : nullptr;
    pass_through = any_pass_through ? (split ? NewScene() : scene) : nullptr;
    for (const auto& [geom, id] : geometries) {
      if (split)
        rtcAttachGeometryByID(shapes[id].set == kPassThroughShapes ? pass_through : blocking, geom, id);
      rtcReleaseGeometry(geom);  // the scenes hold their own references
    }
    geometries.clear();
    if (split) {
      rtcCommitScene(blocking);
      rtcCommitScene(pass_through);
    }
  }

  RTCScene SceneOf(unsigned set) const {
    return set == kAllShapes ? scene : (set == kBlockingShapes ? blocking : pass_through);
  }
};

Accel::Accel(const std::vector<Shape>& shapes, const std::vector<bool>& pass_through)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.device = rtcNewDevice(nullptr);
  if (m.device == nullptr) {
    throw std::runtime_error("embree: cannot create device (error " +
                             std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))) + ")");
  }
  rtcSetDeviceErrorFunction(m.device, ErrorCallback, nullptr);
  m.scene = m.NewScene();

  m.shapes.resize(shapes.size());
  for (size_t i = 0; i < shapes.size(); ++i) {
    const Shape& s = shapes[i];
    ShapeRecord& rec = m.shapes[i];
    rec.type = s.type;
    rec.interior_medium = s.interior_medium;
    rec.set = i < pass_through.size() && pass_through[i] ? kPassThroughShapes : kBlockingShapes;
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
  m.CommitScenes();
  if (const RTCError err = rtcGetDeviceError(m.device); err != RTC_ERROR_NONE) {
    throw std::runtime_error("embree: scene build failed (error " + std::to_string(static_cast<int>(err)) +
                             ")");
  }
}

Accel::~Accel() = default;

bool Accel::Intersect(const Ray& ray, SurfaceHit* hit, unsigned shapes) const {
  const RTCScene scene = impl_->SceneOf(shapes);
  if (!(ray.tmax > 0) || scene == nullptr) return false;  // empty interval; also keeps NaN away from Embree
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

  rtcIntersect1(scene, &c.ctx, &rh);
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
    hit->n = s.normals[rh.hit.primID];
    // Embree's float t is off by ~1e-7 of the ray's coordinates: from a
    // camera 1e3 away, 1e-4, more than the surface offset of the rays that
    // continue from the hit (SurfaceEpsilon), which then meet the same face
    // again. The triangle's plane in double gives t to double precision.
    const double denom = Dot(ray.d, hit->n);
    if (denom != 0) {
      const Vec3& v0 = s.positions[s.triangles[rh.hit.primID][0]];
      const double t = Dot(v0 - ray.o, hit->n) / denom;
      const double scale = hit->t + std::max({std::abs(ray.o.x), std::abs(ray.o.y), std::abs(ray.o.z)});
      if (t > 0 && t < ray.tmax && std::abs(t - hit->t) <= 1e-5 * scale) hit->t = t;
    }
    hit->p = ray.At(hit->t);
    hit->prim = static_cast<int>(rh.hit.primID);
  }
  hit->shape = static_cast<int>(rh.hit.geomID);
  return true;
}

bool Accel::Occluded(const Ray& ray, unsigned shapes) const {
  const RTCScene scene = impl_->SceneOf(shapes);
  if (!(ray.tmax > 0) || scene == nullptr) return false;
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

  rtcOccluded1(scene, &c.ctx, &r);
  return r.tfar < 0;
}

bool Accel::ClosestBoundary(const Vec3& x, int medium, BoundaryPoint* out) const {
  if (!IsFinite(x)) return false;
  const Impl& m = *impl_;

  // Spheres: |x - c| against the radius, in a plain loop (scenes hold few).
  int sphere = -1;
  double sphere_d = kInf;
  for (const unsigned id : m.spheres) {
    const ShapeRecord& s = m.shapes[id];
    if (medium >= 0 && s.interior_medium != medium) continue;
    const double d = std::abs(s.radius - Length(x - s.center));
    if (d < sphere_d) {
      sphere_d = d;
      sphere = static_cast<int>(id);
    }
  }

  // Triangles: Embree's point query visits the leaves within the radius,
  // which starts at the nearest sphere and shrinks with each closer triangle.
  BoundaryQuery q;
  q.shapes = m.shapes.data();
  q.x = x;
  q.medium = medium;
  q.best_d2 = sphere >= 0 ? sphere_d * sphere_d : kInf;
  if (m.HasMesh(medium)) {
    RTCPointQuery pq;
    pq.x = static_cast<float>(x.x);
    pq.y = static_cast<float>(x.y);
    pq.z = static_cast<float>(x.z);
    pq.time = 0.0f;
    // Float vertices are within 2^-24 of the extent per coordinate of the
    // double ones; 1e-6 of it leaves a margin of about ten.
    q.slack = Length(x - Vec3(pq.x, pq.y, pq.z)) + 1e-6 * m.extent;
    pq.radius = sphere >= 0 ? QueryRadius(sphere_d, q.slack) : std::numeric_limits<float>::infinity();
    RTCPointQueryContext ctx;
    rtcInitPointQueryContext(&ctx);
    rtcPointQuery(m.scene, &pq, &ctx, BoundaryQueryTriangle, &q);
  }

  // On the surface within rounding: n is the surface normal, not p - x.
  const double on_surface = 1e-12 * m.extent;
  if (q.best_geom != RTC_INVALID_GEOMETRY_ID) {
    const ShapeRecord& s = m.shapes[q.best_geom];
    const Vec3& normal = s.normals[q.best_prim];
    out->p = q.best_p;
    out->distance = std::sqrt(q.best_d2);
    if (out->distance <= on_surface) {
      out->n = normal;
    } else if (q.best_face) {
      // p - x is along the normal: its sign, without the rounding of p - x.
      out->n = Dot(x - q.best_p, normal) > 0 ? -normal : normal;
    } else {
      out->n = (q.best_p - x) / out->distance;
    }
    out->shape = static_cast<int>(q.best_geom);
    return true;
  }
  if (sphere >= 0) {
    const ShapeRecord& s = m.shapes[sphere];
    const Vec3 f = x - s.center;
    const double dc = Length(f);
    // Below 1e-150 the squares in Length underflow; the centre picks +z.
    const Vec3 u = dc > 1e-150 ? f / dc : Vec3(0, 0, 1);
    out->p = s.center + s.radius * u;
    out->distance = sphere_d;
    out->n = dc <= s.radius || sphere_d <= on_surface ? u : -u;
    out->shape = sphere;
    return true;
  }
  return false;
}

}  // namespace haze
