// The scene loader on good input: every shipped scene, the meaning of each
// key, mesh files with transforms, orientation rules and the scene hash.
// Bad input is covered by tests/e2e/bad_scene_test.cpp.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "engine/scene/scene.h"
#include "engine/util/json_params.h"
#include "tests/common/temp_dir.h"

namespace haze {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kScenes = fs::path(HAZE_SOURCE_DIR) / "configs" / "scenes";

using test::TempDir;

// Closed cube [-0.5, 0.5]^3 as quads wound counter-clockwise seen from outside.
constexpr const char* kCubeObj = R"(v -0.5 -0.5 -0.5
v 0.5 -0.5 -0.5
v 0.5 0.5 -0.5
v -0.5 0.5 -0.5
v -0.5 -0.5 0.5
v 0.5 -0.5 0.5
v 0.5 0.5 0.5
v -0.5 0.5 0.5
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f 4 8 7 3
f 1 5 8 4
f 2 3 7 6
)";

// The same cube wound inward.
constexpr const char* kInwardCubeObj = R"(v -0.5 -0.5 -0.5
v 0.5 -0.5 -0.5
v 0.5 0.5 -0.5
v -0.5 0.5 -0.5
v -0.5 -0.5 0.5
v 0.5 -0.5 0.5
v 0.5 0.5 0.5
v -0.5 0.5 0.5
f 2 3 4 1
f 8 7 6 5
f 5 6 2 1
f 3 7 8 4
f 4 8 5 1
f 6 7 3 2
)";

// One triangle in the xy plane, normal +z: an open mesh.
constexpr const char* kTriangleObj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

// A valid scene with one point light and the given shapes.
json SceneWith(const json& shapes) {
  json j = json::parse(R"({
    "description": "unit test scene",
    "camera": {"eye": [0, 0, 10], "target": [0, 0, 0], "fov": 30, "resolution": [16, 16]},
    "media": [{"name": "fog", "sigma_a": 0.1, "sigma_s": 0.9}],
    "materials": [{"name": "white", "type": "diffuse"}, {"name": "clear", "type": "null"}],
    "lights": [{"type": "point", "position": [0, 5, 0], "intensity": 1}]
  })");
  j["shapes"] = shapes;
  return j;
}

void ExpectNear(const Vec3& a, const Vec3& b, double tol = 1e-9) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

// Every triangle's normal points away from the mesh's centre (convex meshes).
void ExpectOutward(const Shape& s) {
  const Bounds3 b = s.Bounds();
  const Vec3 c = (b.lo + b.hi) * 0.5;
  for (size_t i = 0; i < s.triangles.size(); ++i) {
    const auto& t = s.triangles[i];
    const Vec3 centroid = (s.positions[t[0]] + s.positions[t[1]] + s.positions[t[2]]) / 3.0;
    EXPECT_GT(Dot(s.TriangleNormal(int(i)), centroid - c), 0) << "triangle " << i;
  }
}

TEST(SceneLoader, LoadsEveryShippedScene) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(kScenes))
    if (e.path().extension() == ".json") files.push_back(e.path());
  ASSERT_GE(files.size(), 4u);
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    std::unique_ptr<Scene> scene;
    ASSERT_NO_THROW(scene = LoadScene(f.string()));
    EXPECT_FALSE(scene->description.empty());
    EXPECT_FALSE(scene->lights.empty());
    EXPECT_NE(scene->hash, 0u);
    ASSERT_NE(scene->accel, nullptr);
    EXPECT_LE(scene->camera.width, 160);
    EXPECT_LE(scene->camera.height, 128);
    EXPECT_GT(scene->BoundingRadius(), 0);
    // Every area light emits toward the rest of the scene.
    const Vec3 middle = (scene->bounds.lo + scene->bounds.hi) * 0.5;
    for (const Light& l : scene->lights) {
      if (l.type != LightType::kArea) continue;
      const Shape& s = scene->shapes[size_t(l.shape)];
      if (s.type != ShapeType::kMesh || s.closed) continue;
      const Bounds3 b = s.Bounds();
      const Vec3 n = s.emit_front ? s.TriangleNormal(0) : -s.TriangleNormal(0);
      EXPECT_GT(Dot(n, middle - (b.lo + b.hi) * 0.5), 0) << s.name << " faces away from the scene";
    }
    // The centre of the image sees something.
    SurfaceHit hit;
    EXPECT_TRUE(scene->Intersect(
        scene->camera.GenerateRay(scene->camera.width / 2.0, scene->camera.height / 2.0), &hit));
  }
}

TEST(SceneLoader, CornellWallsFaceIntoTheBox) {
  const auto scene = LoadScene((kScenes / "cornell_box_medium.json").string());
  const Vec3 inside(0, 1, 0);
  int walls = 0;
  for (const Shape& s : scene->shapes) {
    if (s.type != ShapeType::kMesh || !s.emission.IsBlack()) continue;
    const Bounds3 b = s.Bounds();
    EXPECT_GT(Dot(s.TriangleNormal(0), inside - (b.lo + b.hi) * 0.5), 0) << s.name;
    ++walls;
  }
  EXPECT_EQ(walls, 5);
  ASSERT_EQ(scene->lights.size(), 1u);
  EXPECT_LT(scene->shapes[size_t(scene->lights[0].shape)].TriangleNormal(0).y, -0.99);
}

TEST(SceneLoader, ThickSlabIsWhatTheTestsExpect) {
  const auto scene = LoadScene((kScenes / "thick_slab.json").string());
  EXPECT_EQ(scene->camera.type, Camera::Type::kOrthographic);
  ASSERT_EQ(scene->media.size(), 1u);
  const Medium& m = scene->media[0];
  const Bounds3 b = scene->shapes[0].Bounds();
  const double optical_thickness = m.sigma_t.r * (b.hi.y - b.lo.y);
  EXPECT_NEAR(optical_thickness, 10.0, 1e-9);
  EXPECT_NEAR(m.Albedo().r, 0.95, 1e-12);
  ASSERT_EQ(scene->lights.size(), 1u);
  EXPECT_EQ(scene->lights[0].type, LightType::kDirectional);
  ExpectNear(scene->lights[0].direction, Vec3(0, -1, 0));
  SurfaceHit hit;
  ASSERT_TRUE(scene->Intersect(scene->camera.GenerateRay(64, 64), &hit));
  EXPECT_NEAR(hit.p.y, 0.25, 1e-6);
  EXPECT_GT(hit.n.y, 0.99);
}

TEST(SceneLoader, MediaCameraMaterialsAndLights) {
  json j = SceneWith(json::parse(R"([
    {"type": "sphere", "material": "clear", "medium": "milk", "center": [0, 0, 0], "radius": 1},
    {"type": "rectangle", "name": "lamp", "material": "white", "emission": [1, 2, 3], "emission_side": "back",
     "center": [0, 3, 0], "u": [1, 0, 0], "v": [0, 0, -1]}
  ])"));
  j["media"].push_back(
      json::parse(R"({"name": "milk", "sigma_t": [1, 2, 4], "albedo": [0.5, 0.25, 1], "g": -0.5,
                                       "scale": 2})"));
  j["camera"] = json::parse(R"({"eye": [0, 0, 10], "target": [0, 0, 0], "fov": 60, "fov_axis": "horizontal",
                                "resolution": [40, 20]})");
  j["materials"].push_back(json::parse(R"({"name": "glass", "type": "dielectric", "ior": 1.33})"));
  j["lights"].push_back(json::parse(R"({"type": "spot", "position": [0, 5, 0], "target": [0, 0, 0],
                                        "intensity": 2, "cone_degrees": 30, "falloff_degrees": 20})"));
  j["lights"].push_back(json::parse(R"({"type": "directional", "direction": [0, -2, 0], "irradiance": 3})"));
  const auto scene = ParseScene(j, "test.json", ".");

  ASSERT_EQ(scene->media.size(), 2u);
  const Medium& fog = scene->media[0];
  EXPECT_NEAR(fog.sigma_t.g, 1.0, 1e-15);
  const Medium& milk = scene->media[1];
  EXPECT_EQ(milk.sigma_s, RGB(1, 1, 8));  // albedo * sigma_t * scale
  EXPECT_EQ(milk.sigma_a, RGB(1, 3, 0));
  EXPECT_EQ(milk.sigma_t, milk.sigma_a + milk.sigma_s);
  EXPECT_EQ(milk.g, -0.5);
  EXPECT_EQ(scene->camera_medium, -1);
  {
    // The camera medium fills space, so the directional light has to go.
    json k = j;
    k["camera_medium"] = "fog";
    k["lights"].erase(k["lights"].size() - 1);
    EXPECT_EQ(ParseScene(k, "test.json", ".")->camera_medium, 0);
  }
  EXPECT_EQ(scene->shapes[0].interior_medium, 1);
  EXPECT_EQ(scene->shapes[0].name, "shapes/0");
  EXPECT_EQ(scene->shapes[1].name, "lamp");

  EXPECT_TRUE(scene->camera.fov_horizontal);
  EXPECT_EQ(scene->camera.width, 40);
  EXPECT_NEAR(scene->camera.half_w, std::tan(kPi / 6), 1e-12);

  EXPECT_EQ(scene->materials[0].reflectance, RGB(0.5));
  EXPECT_EQ(scene->materials[2].type, MaterialType::kDielectric);
  EXPECT_EQ(scene->materials[2].ior, 1.33);

  // Delta lights in file order, then the area light.
  ASSERT_EQ(scene->lights.size(), 4u);
  EXPECT_EQ(scene->lights[1].type, LightType::kSpot);
  EXPECT_NEAR(scene->lights[1].cos_total_width, std::cos(kPi / 6), 1e-12);
  EXPECT_NEAR(scene->lights[1].cos_falloff_start, std::cos(kPi / 9), 1e-12);
  ExpectNear(scene->lights[1].direction, Vec3(0, -1, 0));
  ExpectNear(scene->lights[2].direction, Vec3(0, -1, 0));
  EXPECT_EQ(scene->lights[2].irradiance, RGB(3));
  const Light& area = scene->lights[3];
  EXPECT_EQ(area.type, LightType::kArea);
  EXPECT_EQ(area.shape, 1);
  EXPECT_NEAR(area.area, 1.0, 1e-12);
  ASSERT_EQ(area.triangle_cdf.size(), 2u);
  EXPECT_EQ(area.triangle_cdf.back(), 1.0);
  EXPECT_EQ(scene->shape_light, (std::vector<int>{-1, 3}));

  // u x v = [1,0,0] x [0,0,-1] = +y; the lamp emits on the back side (-y).
  const Shape& lamp = scene->shapes[1];
  ExpectNear(lamp.TriangleNormal(0), Vec3(0, 1, 0));
  EXPECT_FALSE(lamp.emit_front);
  EXPECT_EQ(lamp.emission, RGB(1, 2, 3));
  EXPECT_FALSE(lamp.closed);
  EXPECT_TRUE(scene->shapes[0].closed);
}

TEST(SceneLoader, OrthographicCamera) {
  json j = SceneWith(
      json::parse(R"([{"type": "sphere", "material": "white", "center": [0, 0, 0], "radius": 1}])"));
  j["camera"] =
      json::parse(R"({"type": "orthographic", "eye": [0, 5, 0], "target": [0, 0, 0], "up": [0, 0, -1],
                                "extent": 4, "resolution": [20, 10]})");
  const auto scene = ParseScene(j, "test.json", ".");
  EXPECT_EQ(scene->camera.type, Camera::Type::kOrthographic);
  EXPECT_EQ(scene->camera.half_w, 2.0);
  EXPECT_EQ(scene->camera.half_h, 1.0);
  // Pixel (0, 0) is the top-left: up is -z, right is +x.
  const Ray r = scene->camera.GenerateRay(0, 0);
  EXPECT_LT(r.o.x, 0);
  EXPECT_LT(r.o.z, 0);
}

TEST(SceneLoader, FluxMeterCountsCrossingsTowardItsFace) {
  json j = SceneWith(
      json::parse(R"([{"type": "sphere", "material": "white", "center": [0, -3, 0], "radius": 1}])"));
  j["camera"] = json::parse(R"({"type": "flux_meter", "eye": [0, 1, 0], "target": [0, -3, 0], "up": [0, 0, 1],
                                "extent": 4, "resolution": [4, 2]})");
  const auto scene = ParseScene(j, "test.json", ".");
  const Camera& m = scene->camera;
  EXPECT_EQ(m.type, Camera::Type::kFluxMeter);
  EXPECT_DOUBLE_EQ(m.MeterImportance(), 8.0 / (4.0 * 2.0));  // pixels per unit area
  // Upward through the meter (toward its face, which looks down): counted,
  // in the pixel it crosses; the right half of the image is -x (up is +z).
  EXPECT_EQ(m.CrossMeter({-1.5, 0, 0.5}, {0, 1, 0}, kInf).pixel, 0 * 4 + 3);
  EXPECT_EQ(m.CrossMeter({0.5, 0, -0.5}, {0, 1, 0}, kInf).pixel, 1 * 4 + 1);
  EXPECT_DOUBLE_EQ(m.CrossMeter({0.5, -1, -0.5}, {0, 0.5, 0}, kInf).t, 4.0);  // where it crosses
  EXPECT_EQ(m.CrossMeter({0.5, 0, -0.5}, {0, 1, 0}, 0.99).pixel, -1);         // ends before the meter
  EXPECT_EQ(m.CrossMeter({0.5, 2, -0.5}, {0, -1, 0}, kInf).pixel, -1);        // travelling away from the face
  EXPECT_EQ(m.CrossMeter({2.5, 0, 0}, {0, 1, 0}, kInf).pixel, -1);            // beside the rectangle
  EXPECT_EQ(m.CrossMeter({0, 0, 0}, {1, 0, 0}, kInf).pixel, -1);              // parallel
}

TEST(SceneLoader, BoxWithTransformIsClosedAndOutward) {
  const json shapes = json::parse(R"([{"type": "box", "material": "clear", "medium": "fog",
    "min": [-1, -1, -1], "max": [1, 1, 1],
    "transform": {"scale": [1, 2, 3], "rotate": {"axis": [0, 0, 1], "degrees": 90}, "translate": [5, 0, 0]}}])");
  const auto scene = ParseScene(SceneWith(shapes), "test.json", ".");
  const Shape& box = scene->shapes[0];
  EXPECT_TRUE(box.closed);
  EXPECT_NEAR(SignedVolume(box), 48.0, 1e-9);
  // Scale first (half extents 1, 2, 3), then rotate about z: x <-> y.
  ExpectNear(box.Bounds().lo, Vec3(3, -1, -3));
  ExpectNear(box.Bounds().hi, Vec3(7, 1, 3));
  ExpectOutward(box);
}

TEST(SceneLoader, MeshFileWithTransform) {
  TempDir dir;
  dir.Write("cube.obj", kCubeObj);
  const json shapes =
      json::parse(R"([{"type": "mesh", "file": "cube.obj", "material": "clear", "medium": "fog",
    "transform": {"scale": [2, 4, 6],
                  "rotate": [{"axis": [0, 0, 1], "degrees": 90}, {"axis": [1, 0, 0], "degrees": 90}],
                  "translate": [1, 2, 3]}}])");
  const auto scene = ParseScene(SceneWith(shapes), "test.json", dir.str());
  const Shape& cube = scene->shapes[0];
  EXPECT_EQ(cube.type, ShapeType::kMesh);
  EXPECT_EQ(cube.positions.size(), 8u);
  EXPECT_EQ(cube.triangles.size(), 12u);
  EXPECT_TRUE(cube.closed);
  EXPECT_NEAR(SignedVolume(cube), 48.0, 1e-9);
  // Half extents (1, 2, 3) -> rotate z: (2, 1, 3) -> then rotate x: (2, 3, 1).
  ExpectNear(cube.Bounds().lo, Vec3(-1, -1, 2));
  ExpectNear(cube.Bounds().hi, Vec3(3, 5, 4));
  ExpectOutward(cube);
}

TEST(SceneLoader, ClosedMeshesAreOrientedOutward) {
  TempDir dir;
  dir.Write("inward.obj", kInwardCubeObj);
  dir.Write("cube.obj", kCubeObj);
  const json shapes = json::parse(R"([
    {"type": "mesh", "file": "inward.obj", "material": "clear", "medium": "fog"},
    {"type": "mesh", "file": "cube.obj", "material": "clear", "medium": "fog",
     "transform": {"scale": [-1, 1, 1], "translate": [3, 0, 0]}},
    {"type": "box", "material": "white", "min": [0, 0, 0], "max": [1, 1, 1],
     "transform": {"scale": [1, 1, -2]}}
  ])");
  const auto scene = ParseScene(SceneWith(shapes), "test.json", dir.str());
  for (const Shape& s : scene->shapes) {
    SCOPED_TRACE(s.name);
    EXPECT_TRUE(s.closed);
    EXPECT_GT(SignedVolume(s), 0);
    ExpectOutward(s);
  }
}

TEST(SceneLoader, MirroredOpenMeshKeepsItsNormal) {
  TempDir dir;
  dir.Write("tri.obj", kTriangleObj);
  // Mirroring x leaves a +z normal at +z; without the winding fix it would flip.
  const json shapes = json::parse(R"([
    {"type": "mesh", "file": "tri.obj", "material": "white"},
    {"type": "mesh", "file": "tri.obj", "material": "white", "transform": {"scale": [-1, 1, 1]}},
    {"type": "mesh", "file": "tri.obj", "material": "white", "transform": {"scale": [1, 1, -1]}}
  ])");
  const auto scene = ParseScene(SceneWith(shapes), "test.json", dir.str());
  EXPECT_FALSE(scene->shapes[0].closed);
  ExpectNear(scene->shapes[0].TriangleNormal(0), Vec3(0, 0, 1));
  ExpectNear(scene->shapes[1].TriangleNormal(0), Vec3(0, 0, 1));
  ExpectNear(scene->shapes[2].TriangleNormal(0), Vec3(0, 0, -1));
}

TEST(SceneLoader, HashFollowsJsonAndMeshBytes) {
  TempDir dir;
  const fs::path obj = dir.Write("cube.obj", kCubeObj);
  const std::string text = SceneWith(json::parse(R"([
    {"type": "mesh", "file": "cube.obj", "material": "clear", "medium": "fog"}])"))
                               .dump(2);
  const fs::path scene_file = dir.Write("scene.json", text);

  const uint64_t h1 = LoadScene(scene_file.string())->hash;
  EXPECT_EQ(LoadScene(scene_file.string())->hash, h1);

  // Whitespace does not matter (the JSON is hashed canonically), nor does the file name.
  const fs::path compact = dir.Write("compact.json", json::parse(text).dump());
  EXPECT_EQ(LoadScene(compact.string())->hash, h1);

  // A change in the mesh file changes the hash, even with the JSON unchanged.
  std::ofstream(obj, std::ios::app) << "# edited\n";
  const uint64_t h2 = LoadScene(scene_file.string())->hash;
  EXPECT_NE(h2, h1);

  // So does a change in the JSON.
  json changed = json::parse(text);
  changed["description"] = "another description";
  dir.Write("scene.json", changed.dump());
  EXPECT_NE(LoadScene(scene_file.string())->hash, h2);
}

TEST(SceneLoader, MeshPathsResolveAgainstTheSceneDirectory) {
  TempDir dir;
  const fs::path sub = fs::path(dir.str()) / "meshes";
  fs::create_directories(sub);
  std::ofstream(sub / "cube.obj") << kCubeObj;
  const std::string text =
      SceneWith(json::parse(R"([{"type": "mesh", "file": "meshes/cube.obj", "material": "white"}])")).dump();
  const fs::path scene_file = dir.Write("scene.json", text);
  const auto scene = LoadScene(scene_file.string());
  EXPECT_EQ(scene->shapes[0].triangles.size(), 12u);
}

// The complete example in the format reference must stay a valid scene.
TEST(SceneLoader, DocumentationExampleLoads) {
  std::ifstream in(fs::path(HAZE_SOURCE_DIR) / "docs" / "scene-format.md");
  const std::string doc((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t example = doc.find("## Example");
  ASSERT_NE(example, std::string::npos);
  const size_t begin = doc.find("```json\n", example);
  ASSERT_NE(begin, std::string::npos);
  const size_t end = doc.find("```", begin + 8);
  ASSERT_NE(end, std::string::npos);
  const auto scene = ParseScene(json::parse(doc.substr(begin + 8, end - begin - 8)), "scene-format.md", ".");
  EXPECT_EQ(scene->lights.size(), 2u);
  EXPECT_LT(scene->shapes[2].TriangleNormal(0).y, -0.99);
}

TEST(SceneLoader, BoundingRadius) {
  const json shapes =
      json::parse(R"([{"type": "sphere", "material": "white", "center": [1, 2, 3], "radius": 2},
    {"type": "box", "material": "white", "min": [-1, -2, -3], "max": [0, 0, 0]}])");
  const auto scene = ParseScene(SceneWith(shapes), "test.json", ".");
  ExpectNear(scene->bounds.lo, Vec3(-1, -2, -3));
  ExpectNear(scene->bounds.hi, Vec3(3, 4, 5));
  EXPECT_NEAR(scene->BoundingRadius(), 0.5 * std::sqrt(16.0 + 36.0 + 64.0), 1e-12);
}

}  // namespace
}  // namespace haze
