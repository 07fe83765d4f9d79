#include "engine/scene/shapes.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include "tests/common/expect_vec.h"

namespace haze {
namespace {

using test::ExpectVecNear;

namespace fs = std::filesystem;

// A scratch directory per test, removed afterwards.
class ShapeFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::path(::testing::TempDir()) / (std::string("haze_shapes_") + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }

  fs::path dir_;
};

TEST(ShapeTest, RectangleGeometry) {
  const Shape r = MakeRectangle({1, 2, 3}, {2, 0, 0}, {0, 3, 0});
  EXPECT_EQ(r.type, ShapeType::kMesh);
  EXPECT_FALSE(r.closed);
  ASSERT_EQ(r.positions.size(), 4u);
  ASSERT_EQ(r.triangles.size(), 2u);
  EXPECT_DOUBLE_EQ(r.Area(), 6.0);
  EXPECT_DOUBLE_EQ(r.TriangleArea(0), 3.0);
  for (int i = 0; i < 2; ++i) EXPECT_EQ(r.TriangleNormal(i), Vec3(0, 0, 1));
  const Bounds3 b = r.Bounds();
  EXPECT_EQ(b.lo, Vec3(0, 0.5, 3));
  EXPECT_EQ(b.hi, Vec3(2, 3.5, 3));
  EXPECT_FALSE(IsClosedMesh(r.triangles));
}

TEST(ShapeTest, RectangleNormalFollowsEdgeOrder) {
  // Swapping the edges flips the normal: normal = normalize(cross(u, v)).
  const Shape r = MakeRectangle({0, 0, 0}, {0, 3, 0}, {2, 0, 0});
  for (int i = 0; i < 2; ++i) EXPECT_EQ(r.TriangleNormal(i), Vec3(0, 0, -1));
  // A tilted parallelogram: area is |u x v|.
  const Vec3 u(1, 1, 0), v(0, 1, 1);
  const Shape p = MakeRectangle({5, 5, 5}, u, v);
  EXPECT_NEAR(p.Area(), Length(Cross(u, v)), 1e-14);
  for (int i = 0; i < 2; ++i) ExpectVecNear(p.TriangleNormal(i), Normalize(Cross(u, v)), 1e-15);
}

TEST(ShapeTest, SphereAreaAndBounds) {
  Shape s;
  s.type = ShapeType::kSphere;
  s.center = {1, -2, 3};
  s.radius = 0.5;
  EXPECT_DOUBLE_EQ(s.Area(), kPi);
  const Bounds3 b = s.Bounds();
  EXPECT_EQ(b.lo, Vec3(0.5, -2.5, 2.5));
  EXPECT_EQ(b.hi, Vec3(1.5, -1.5, 3.5));
  EXPECT_NEAR(SignedVolume(s), 4.0 / 3.0 * kPi / 8.0, 1e-15);
}

TEST(ShapeTest, BoxIsClosedWithOutwardNormals) {
  const Vec3 lo(-1, 0, 2), hi(1, 3, 2.5);
  const Shape box = MakeBox(lo, hi);
  EXPECT_TRUE(box.closed);
  EXPECT_EQ(box.positions.size(), 8u);
  ASSERT_EQ(box.triangles.size(), 12u);
  EXPECT_TRUE(IsClosedMesh(box.triangles));
  const Vec3 mid = 0.5 * (lo + hi);
  for (int i = 0; i < 12; ++i) {
    const auto& t = box.triangles[i];
    const Vec3 centroid = (box.positions[t[0]] + box.positions[t[1]] + box.positions[t[2]]) / 3.0;
    const Vec3 n = box.TriangleNormal(i);
    EXPECT_GT(Dot(n, centroid - mid), 0) << "triangle " << i;
    // Axis-aligned: exactly one component is +-1.
    EXPECT_DOUBLE_EQ(std::abs(n.x) + std::abs(n.y) + std::abs(n.z), 1.0);
  }
  EXPECT_DOUBLE_EQ(box.Area(), 2 * (2 * 3 + 2 * 0.5 + 3 * 0.5));
  EXPECT_DOUBLE_EQ(SignedVolume(box), 2 * 3 * 0.5);
  const Bounds3 b = box.Bounds();
  EXPECT_EQ(b.lo, lo);
  EXPECT_EQ(b.hi, hi);
}

TEST(ShapeTest, BoxAcceptsSwappedCorners) {
  const Shape box = MakeBox({1, 1, 1}, {-1, -1, -1});
  EXPECT_DOUBLE_EQ(SignedVolume(box), 8.0);
  EXPECT_TRUE(IsClosedMesh(box.triangles));
}

TEST(ShapeTest, SignedVolumeFarFromOrigin) {
  const Shape box = MakeBox({1e6, 1e6, 1e6}, {1e6 + 2, 1e6 + 3, 1e6 + 4});
  EXPECT_NEAR(SignedVolume(box), 24.0, 1e-9);
}

TEST(ShapeTest, FlipOrientation) {
  Shape box = MakeBox({0, 0, 0}, {1, 2, 3});
  const Shape original = box;
  FlipOrientation(box);
  EXPECT_DOUBLE_EQ(SignedVolume(box), -6.0);
  EXPECT_TRUE(IsClosedMesh(box.triangles));
  for (int i = 0; i < 12; ++i) EXPECT_EQ(box.TriangleNormal(i), -original.TriangleNormal(i));
  FlipOrientation(box);
  EXPECT_EQ(box.triangles, original.triangles);
}

TEST(ShapeTest, OpenOrInconsistentMeshesAreNotClosed) {
  const Shape box = MakeBox({0, 0, 0}, {1, 1, 1});
  auto missing = box.triangles;
  missing.pop_back();
  EXPECT_FALSE(IsClosedMesh(missing));

  auto flipped_one = box.triangles;
  std::swap(flipped_one[3][1], flipped_one[3][2]);
  EXPECT_FALSE(IsClosedMesh(flipped_one));

  auto doubled = box.triangles;
  doubled.insert(doubled.end(), box.triangles.begin(), box.triangles.end());
  EXPECT_FALSE(IsClosedMesh(doubled));  // each edge in four triangles

  EXPECT_FALSE(IsClosedMesh({}));
  EXPECT_FALSE(IsClosedMesh({{0, 0, 1}}));
}

TEST(ShapeTest, TwoDisjointBoxesAreClosed) {
  const Shape a = MakeBox({0, 0, 0}, {1, 1, 1});
  auto tris = a.triangles;
  for (auto t : a.triangles) tris.push_back({t[0] + 8, t[1] + 8, t[2] + 8});
  EXPECT_TRUE(IsClosedMesh(tris));
}

// Outward winding (counter-clockwise seen from outside), shared vertices.
constexpr const char* kPlyCube = R"(ply
format ascii 1.0
comment unit cube
element vertex 8
property float x
property float y
property float z
element face 6
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
1 1 0
0 1 0
0 0 1
1 0 1
1 1 1
0 1 1
4 0 3 2 1
4 4 5 6 7
4 0 1 5 4
4 2 3 7 6
4 1 2 6 5
4 3 0 4 7
)";

constexpr const char* kObjCube = R"(# unit cube, quads, 1-based indices
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f 3 4 8 7
f 2 3 7 6
f 4 1 5 8
)";

void ExpectUnitCube(const std::vector<Vec3>& positions,
                    const std::vector<std::array<uint32_t, 3>>& triangles) {
  EXPECT_EQ(triangles.size(), 12u);
  EXPECT_EQ(positions.size(), 8u);
  EXPECT_TRUE(IsClosedMesh(triangles));
  Shape s;
  s.positions = positions;
  s.triangles = triangles;
  EXPECT_NEAR(SignedVolume(s), 1.0, 1e-12);
  EXPECT_NEAR(s.Area(), 6.0, 1e-12);
}

TEST_F(ShapeFileTest, LoadsPlyCube) {
  std::vector<Vec3> positions;
  std::vector<std::array<uint32_t, 3>> triangles;
  LoadMeshFile(Write("cube.ply", kPlyCube), positions, triangles);
  ExpectUnitCube(positions, triangles);
}

TEST_F(ShapeFileTest, LoadsObjCube) {
  std::vector<Vec3> positions;
  std::vector<std::array<uint32_t, 3>> triangles;
  LoadMeshFile(Write("cube.obj", kObjCube), positions, triangles);
  ExpectUnitCube(positions, triangles);
}

TEST_F(ShapeFileTest, MergesDuplicatedPositions) {
  // Each face has its own four vertices and a distinct normal, so assimp's
  // JoinIdenticalVertices cannot merge them; the loader must.
  std::string obj =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
      "vn 0 0 -1\nvn 0 0 1\nvn 0 -1 0\nvn 0 1 0\nvn 1 0 0\nvn -1 0 0\n";
  const int faces[6][4] = {{1, 4, 3, 2}, {5, 6, 7, 8}, {1, 2, 6, 5},
                           {3, 4, 8, 7}, {2, 3, 7, 6}, {4, 1, 5, 8}};
  for (int f = 0; f < 6; ++f) {
    obj += "f";
    for (int k = 0; k < 4; ++k) {
      obj += ' ';
      obj += std::to_string(faces[f][k]);
      obj += "//";
      obj += std::to_string(f + 1);
    }
    obj += "\n";
  }
  std::vector<Vec3> positions;
  std::vector<std::array<uint32_t, 3>> triangles;
  LoadMeshFile(Write("split.obj", obj), positions, triangles);
  ExpectUnitCube(positions, triangles);
}

TEST_F(ShapeFileTest, ConcatenatesAllMeshes) {
  // Two objects in one OBJ file become one vertex/triangle list.
  const std::string obj =
      "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
      "o b\nv 5 0 0\nv 6 0 0\nv 5 1 0\nf 4 5 6\n";
  std::vector<Vec3> positions;
  std::vector<std::array<uint32_t, 3>> triangles;
  LoadMeshFile(Write("two.obj", obj), positions, triangles);
  ASSERT_EQ(triangles.size(), 2u);
  EXPECT_EQ(positions.size(), 6u);
  Bounds3 b;
  for (const Vec3& p : positions) b.Extend(p);
  EXPECT_EQ(b.lo, Vec3(0, 0, 0));
  EXPECT_EQ(b.hi, Vec3(6, 1, 0));
}

TEST_F(ShapeFileTest, MissingFileThrowsWithPath) {
  const std::string path = (dir_ / "does_not_exist.obj").string();
  std::vector<Vec3> positions;
  std::vector<std::array<uint32_t, 3>> triangles;
  try {
    LoadMeshFile(path, positions, triangles);
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST_F(ShapeFileTest, FileWithoutTrianglesThrows) {
  const std::string path = Write("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  std::vector<Vec3> positions;
  std::vector<std::array<uint32_t, 3>> triangles;
  try {
    LoadMeshFile(path, positions, triangles);
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": ", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace haze
