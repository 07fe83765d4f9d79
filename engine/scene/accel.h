// Ray intersection: the only part of haze that talks to Embree.
// Triangles use Embree's native geometry; spheres are exact user geometry
// intersected in double precision (no tessellation, correct from inside).
#pragma once

#include <memory>
#include <vector>

#include "engine/scene/ray.h"
#include "engine/scene/shapes.h"

namespace haze {

class Accel {
 public:
  explicit Accel(const std::vector<Shape>& shapes);
  ~Accel();
  Accel(const Accel&) = delete;
  Accel& operator=(const Accel&) = delete;

  /// Closest hit with t in (0, ray.tmax). Fills hit and returns true on a hit.
  bool Intersect(const Ray& ray, SurfaceHit* hit) const;
  /// Any hit with t in (0, ray.tmax).
  bool Occluded(const Ray& ray) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace haze
