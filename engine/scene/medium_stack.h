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

}  // namespace haze
