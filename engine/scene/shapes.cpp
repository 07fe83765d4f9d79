#include "engine/scene/shapes.h"

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <utility>

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Importer.hpp>

namespace haze {

namespace {

// Corners of a triangle of a mesh shape.
struct Corners {
  Vec3 p0, p1, p2;
};

Corners TriangleCorners(const Shape& mesh, int prim) {
  const auto& tri = mesh.triangles[static_cast<size_t>(prim)];
  return {mesh.positions[tri[0]], mesh.positions[tri[1]], mesh.positions[tri[2]]};
}

uint64_t EdgeKey(uint32_t from, uint32_t to) { return (static_cast<uint64_t>(from) << 32) | to; }

// Replaces every group of vertices with bit-identical (after -0 == +0)
// positions by its first member, drops vertices nobody references any more
// and triangles that became degenerate. Files often store one vertex per
// face corner; without this a cube would not count as closed.
void MergeEqualPositions(std::vector<Vec3>& positions, std::vector<std::array<uint32_t, 3>>& triangles) {
  const size_t n = positions.size();
  for (Vec3& p : positions) p += Vec3(0.0, 0.0, 0.0);  // -0.0 + 0.0 == +0.0: one key for both zeros

  std::vector<uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  const auto less = [&](uint32_t a, uint32_t b) {
    const Vec3& pa = positions[a];
    const Vec3& pb = positions[b];
    if (pa.x != pb.x) return pa.x < pb.x;
    if (pa.y != pb.y) return pa.y < pb.y;
    if (pa.z != pb.z) return pa.z < pb.z;
    return a < b;  // the first occurrence leads its group
  };
  std::sort(order.begin(), order.end(), less);

  std::vector<uint32_t> representative(n);
  for (size_t i = 0; i < n;) {
    size_t j = i;
    while (j < n && positions[order[j]] == positions[order[i]]) representative[order[j++]] = order[i];
    i = j;
  }

  // Compact in first-use order so the output is deterministic and dense.
  constexpr uint32_t kUnused = ~0u;
  std::vector<uint32_t> new_index(n, kUnused);
  std::vector<Vec3> merged;
  std::vector<std::array<uint32_t, 3>> kept;
  kept.reserve(triangles.size());
  for (const auto& tri : triangles) {
    std::array<uint32_t, 3> out{};
    for (int k = 0; k < 3; ++k) {
      const uint32_t rep = representative[tri[k]];
      if (new_index[rep] == kUnused) {
        new_index[rep] = static_cast<uint32_t>(merged.size());
        merged.push_back(positions[rep]);
      }
      out[k] = new_index[rep];
    }
    if (out[0] != out[1] && out[1] != out[2] && out[2] != out[0]) kept.push_back(out);
  }
  positions = std::move(merged);
  triangles = std::move(kept);
}

}  // namespace

double Shape::TriangleArea(int prim) const {
  const Corners c = TriangleCorners(*this, prim);
  return 0.5 * Length(Cross(c.p1 - c.p0, c.p2 - c.p0));
}

Vec3 Shape::TriangleNormal(int prim) const {
  const Corners c = TriangleCorners(*this, prim);
  return Normalize(Cross(c.p1 - c.p0, c.p2 - c.p0));
}

double Shape::Area() const {
  if (type == ShapeType::kSphere) return 4.0 * kPi * radius * radius;
  double area = 0;
  for (size_t i = 0; i < triangles.size(); ++i) area += TriangleArea(static_cast<int>(i));
  return area;
}

Bounds3 Shape::Bounds() const {
  Bounds3 b;
  if (type == ShapeType::kSphere) {
    const Vec3 r(radius, radius, radius);
    b.Extend(center - r);
    b.Extend(center + r);
    return b;
  }
  for (const Vec3& p : positions) b.Extend(p);
  return b;
}

Shape MakeRectangle(const Vec3& center, const Vec3& edge_u, const Vec3& edge_v) {
  Shape s;
  s.type = ShapeType::kMesh;
  s.closed = false;
  const Vec3 hu = 0.5 * edge_u;
  const Vec3 hv = 0.5 * edge_v;
  s.positions = {center - hu - hv, center + hu - hv, center + hu + hv, center - hu + hv};
  // cross(p1 - p0, p2 - p0) = cross(u, u + v) = cross(u, v) for both halves.
  s.triangles = {{0, 1, 2}, {0, 2, 3}};
  return s;
}

Shape MakeBox(const Vec3& lo, const Vec3& hi) {
  const Vec3 a = Min(lo, hi);
  const Vec3 b = Max(lo, hi);
  Shape s;
  s.type = ShapeType::kMesh;
  s.closed = true;
  // Vertex i has coordinate k at the hi side when bit k of i is set.
  s.positions.resize(8);
  for (uint32_t i = 0; i < 8; ++i) {
    s.positions[i] = {(i & 1) ? b.x : a.x, (i & 2) ? b.y : a.y, (i & 4) ? b.z : a.z};
  }
  for (int k = 0; k < 3; ++k) {
    const int u = (k + 1) % 3;
    const int v = (k + 2) % 3;
    for (uint32_t side = 0; side < 2; ++side) {
      // Corners (0,0), (1,0), (1,1), (0,1) in (u, v) wind around +e_k since
      // cross(e_u, e_v) = e_k for cyclic (k, u, v); reverse them on the lo side.
      const auto corner = [&](uint32_t cu, uint32_t cv) { return (side << k) | (cu << u) | (cv << v); };
      std::array<uint32_t, 4> q = {corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)};
      if (side == 0) std::swap(q[1], q[3]);
      s.triangles.push_back({q[0], q[1], q[2]});
      s.triangles.push_back({q[0], q[2], q[3]});
    }
  }
  return s;
}

bool IsClosedMesh(const std::vector<std::array<uint32_t, 3>>& triangles) {
  if (triangles.empty()) return false;
  std::vector<uint64_t> edges;
  edges.reserve(triangles.size() * 3);
  for (const auto& t : triangles) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t from = t[k];
      const uint32_t to = t[(k + 1) % 3];
      if (from == to) return false;  // degenerate: its "edge" would be its own reverse
      edges.push_back(EdgeKey(from, to));
    }
  }
  std::sort(edges.begin(), edges.end());
  // With every directed edge unique and its reverse present, each undirected
  // edge lies in exactly two triangles that traverse it in opposite directions.
  if (std::adjacent_find(edges.begin(), edges.end()) != edges.end()) return false;
  for (uint64_t e : edges) {
    const uint64_t reverse = (e << 32) | (e >> 32);
    if (!std::binary_search(edges.begin(), edges.end(), reverse)) return false;
  }
  return true;
}

double SignedVolume(const Shape& mesh) {
  if (mesh.type == ShapeType::kSphere) return 4.0 / 3.0 * kPi * mesh.radius * mesh.radius * mesh.radius;
  if (mesh.positions.empty()) return 0;
  // Divergence theorem with tetrahedra fanned from a vertex of the mesh
  // rather than the world origin: same result for closed meshes, less
  // cancellation for meshes far from the origin.
  const Vec3 ref = mesh.positions[0];
  double six_v = 0;
  for (const auto& t : mesh.triangles) {
    const Vec3 a = mesh.positions[t[0]] - ref;
    const Vec3 b = mesh.positions[t[1]] - ref;
    const Vec3 c = mesh.positions[t[2]] - ref;
    six_v += Dot(a, Cross(b, c));
  }
  return six_v / 6.0;
}

void FlipOrientation(Shape& mesh) {
  for (auto& t : mesh.triangles) std::swap(t[1], t[2]);
}

void LoadMeshFile(const std::string& path, std::vector<Vec3>& positions,
                  std::vector<std::array<uint32_t, 3>>& triangles) {
  Assimp::Importer importer;
  // No normal generation: haze uses geometric normals only.
  const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices);
  if (scene == nullptr) throw std::runtime_error(path + ": " + importer.GetErrorString());

  std::vector<Vec3> pos;
  std::vector<std::array<uint32_t, 3>> tris;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* mesh = scene->mMeshes[m];
    const size_t base = pos.size();
    if (base + mesh->mNumVertices > std::numeric_limits<uint32_t>::max()) {
      throw std::runtime_error(path + ": too many vertices");
    }
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D& p = mesh->mVertices[v];
      pos.emplace_back(p.x, p.y, p.z);
      if (!IsFinite(pos.back())) throw std::runtime_error(path + ": non-finite vertex position");
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines survive triangulation
      tris.push_back({static_cast<uint32_t>(base + face.mIndices[0]),
                      static_cast<uint32_t>(base + face.mIndices[1]),
                      static_cast<uint32_t>(base + face.mIndices[2])});
    }
  }
  MergeEqualPositions(pos, tris);
  if (tris.empty()) throw std::runtime_error(path + ": no triangles");
  positions = std::move(pos);
  triangles = std::move(tris);
}

}  // namespace haze
