// Ray intersection and nearest-boundary queries: the only part of haze that
// talks to Embree.
// Triangles use Embree's native geometry; spheres are exact user geometry
// intersected in double precision (no tessellation, correct from inside).
#pragma once

#include <memory>
#include <vector>

#include "engine/scene/ray.h"
#include "engine/scene/shapes.h"

namespace haze {

/// The point of a shape's surface nearest to a query point x.
struct BoundaryPoint {
  Vec3 p;  // on the surface
  // n: unit vector from x toward p (for x inside a closed shape: the outward
  // normal direction); the surface normal when x lies on the surface, i.e.
  // distance <= 1e-12 of the scene's extent (a sphere's outward radial
  // direction, a triangle's geometric normal: outward for closed meshes).
  // For x at a sphere's centre, p is the sphere's top (+z) and n = +z.
  Vec3 n;
  double distance = 0;  // |x - p|
  int shape = -1;       // index into the shapes the Accel was built from
};

/// The shapes a query sees: those that block shadow rays, the index-matched
/// boundaries (null material) that connections cross, or both.
enum ShapeSet : unsigned { kBlockingShapes = 1u, kPassThroughShapes = 2u, kAllShapes = 3u };

class Accel {
 public:
  /// pass_through[i]: shape i is an index-matched boundary (empty: none is).
  explicit Accel(const std::vector<Shape>& shapes, const std::vector<bool>& pass_through = {});
  ~Accel();
  Accel(const Accel&) = delete;
  Accel& operator=(const Accel&) = delete;

  /// Closest hit with t in (0, ray.tmax) among `shapes` (a ShapeSet). Fills
  /// hit and returns true on a hit.
  bool Intersect(const Ray& ray, SurfaceHit* hit, unsigned shapes = kAllShapes) const;
  /// Any hit with t in (0, ray.tmax) among `shapes`.
  bool Occluded(const Ray& ray, unsigned shapes = kAllShapes) const;

  /// Nearest surface point to x over the shapes whose interior_medium ==
  /// medium, or over every shape when medium < 0. False when no such shape
  /// exists (or x is not finite). Exact in double precision: spheres
  /// analytically, triangles with Embree's point query for culling and the
  /// distance computed from the double vertices. Thread-safe, allocation-free.
  bool ClosestBoundary(const Vec3& x, int medium, BoundaryPoint* out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace haze
