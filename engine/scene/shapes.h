// Shapes: analytic spheres and triangle meshes (rectangles, boxes and loaded
// OBJ/PLY files become meshes at load time). Geometry is stored in world space.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "engine/core/math.h"
#include "engine/core/rgb.h"

namespace haze {

enum class ShapeType { kSphere, kMesh };

struct Shape {
  ShapeType type = ShapeType::kMesh;
  std::string name;          // for messages; "shapes/3" when unnamed
  int material = -1;         // index into Scene::materials
  int interior_medium = -1;  // index into Scene::media; -1: the shape holds no medium
  RGB emission;              // emitted radiance; non-black makes this shape an area light
  bool emit_front = true;    // emits on the side the normal points to (else the back side)
  bool closed = false;       // spheres always; meshes when every edge has two faces

  // Sphere.
  Vec3 center;
  double radius = 0;

  // Triangle mesh (world space). Closed meshes are oriented outward at load.
  std::vector<Vec3> positions;
  std::vector<std::array<uint32_t, 3>> triangles;

  double Area() const;
  double TriangleArea(int prim) const;
  Bounds3 Bounds() const;
  /// Unit geometric normal of a triangle (right-handed winding).
  Vec3 TriangleNormal(int prim) const;
};

/// Triangle-mesh builders used by the scene loader.
Shape MakeRectangle(const Vec3& center, const Vec3& edge_u, const Vec3& edge_v);
Shape MakeBox(const Vec3& lo, const Vec3& hi);

/// True when every undirected edge is shared by exactly two triangles with
/// opposite orientation (a closed, consistently wound 2-manifold).
bool IsClosedMesh(const std::vector<std::array<uint32_t, 3>>& triangles);

/// Signed volume of a closed mesh (positive when oriented outward).
double SignedVolume(const Shape& mesh);

/// Reverses the winding of every triangle.
void FlipOrientation(Shape& mesh);

/// Loads vertex positions and triangles of an OBJ or PLY file (assimp).
/// Throws std::runtime_error naming the file on failure.
void LoadMeshFile(const std::string& path, std::vector<Vec3>& positions,
                  std::vector<std::array<uint32_t, 3>>& triangles);

}  // namespace haze
