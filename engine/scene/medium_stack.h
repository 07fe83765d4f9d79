// Which medium a path is in: a small fixed-capacity stack of the closed
// passable shapes (dielectric or null boundary) the path has entered.
// Nested media work as long as shapes nest; no heap allocation per path.
#pragma once

#include "engine/scene/scene.h"

namespace haze {

class MediumStack {
 public:
  static constexpr int kCapacity = 16;

  /// base_medium: the medium outside every shape (Scene::camera_medium).
  explicit MediumStack(int base_medium = -1) : base_(base_medium) {}

  /// Index of the current medium, or -1 for vacuum.
  int Current() const { return size_ > 0 ? medium_[size_ - 1] : base_; }
  int depth() const { return size_; }

  /// Updates the stack for a path crossing the boundary of `shape_index`,
  /// travelling along `dir` at a hit with the shape's normal n.
  void Cross(const Scene& scene, int shape_index, const Vec3& n, const Vec3& dir) {
    if (Dot(dir, n) < 0) {
      Enter(shape_index, scene.shapes[size_t(shape_index)].interior_medium);
    } else {
      Leave(shape_index);
    }
  }

  void Enter(int shape_index, int medium) {
    // Deeper nesting than kCapacity is not a real scene; keep the innermost
    // media correct by dropping the outermost entry.
    if (size_ == kCapacity) {
      for (int i = 1; i < size_; ++i) {
        shape_[i - 1] = shape_[i];
        medium_[i - 1] = medium_[i];
      }
      --size_;
    }
    shape_[size_] = shape_index;
    medium_[size_] = medium;
    ++size_;
  }

  void Leave(int shape_index) {
    // Remove the innermost entry of this shape; leaving a shape the path was
    // never recorded inside (it started inside it) changes nothing.
    for (int i = size_ - 1; i >= 0; --i) {
      if (shape_[i] != shape_index) continue;
      for (int j = i + 1; j < size_; ++j) {
        shape_[j - 1] = shape_[j];
        medium_[j - 1] = medium_[j];
      }
      --size_;
      return;
    }
  }

 private:
  int base_ = -1;
  int size_ = 0;
  int shape_[kCapacity] = {};
  int medium_[kCapacity] = {};
};

/// The stack of a point p: the passable closed shapes that contain it,
/// found by walking a ray from p to infinity and keeping the boundaries it
/// leaves without having entered them (innermost first). For lights and
/// cameras that sit inside media.
inline MediumStack MediumStackAt(const Scene& scene, const Vec3& p) {
  // An irrational-looking direction keeps the walk off edges and axes.
  const Vec3 dir = Normalize(Vec3(0.5773502691896258, 0.6580885780307374, 0.4830137221430251));
  int inside[MediumStack::kCapacity];
  int num_inside = 0;
  int entered[64];
  int num_entered = 0;
  Vec3 origin = p;
  for (int step = 0; step < 64; ++step) {
    SurfaceHit hit;
    if (!scene.Intersect(Ray{origin, dir, kInf}, &hit)) break;
    const Shape& shape = scene.shapes[size_t(hit.shape)];
    const MaterialType type = scene.materials[size_t(shape.material)].type;
    if (shape.closed && (type == MaterialType::kDielectric || type == MaterialType::kNull)) {
      if (Dot(dir, hit.n) < 0) {
        if (num_entered < 64) entered[num_entered++] = hit.shape;
      } else {
        bool matched = false;
        for (int i = num_entered - 1; i >= 0 && !matched; --i) {
          if (entered[i] != hit.shape) continue;
          entered[i] = entered[--num_entered];
          matched = true;
        }
        if (!matched && num_inside < MediumStack::kCapacity) inside[num_inside++] = hit.shape;
      }
    }
    origin = hit.p + dir * SurfaceEpsilon(hit.p);
  }
  MediumStack stack(scene.camera_medium);
  for (int i = num_inside - 1; i >= 0; --i)
    stack.Enter(inside[i], scene.shapes[size_t(inside[i])].interior_medium);
  return stack;
}

}  // namespace haze
