// Bad scene input end to end: every mistake is refused before any rendering
// work, with an InputError naming the file, the JSON pointer of the bad
// value and what was expected.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "engine/scene/scene.h"
#include "engine/util/json_params.h"
#include "tests/common/temp_dir.h"

namespace haze {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A valid scene; each case breaks one thing. Shapes: 0 floor rectangle,
// 1 null sphere holding "fog", 2 emissive rectangle. Materials: 0 white,
// 1 boundary (null), 2 glass. Lights: 0 point.
json Base() {
  return json::parse(R"({
    "description": "bad-input test scene",
    "camera": {"eye": [0, 1, 5], "target": [0, 1, 0], "fov": 40, "resolution": [32, 24]},
    "media": [{"name": "fog", "sigma_a": 0.1, "sigma_s": 1}],
    "materials": [
      {"name": "white", "type": "diffuse"},
      {"name": "boundary", "type": "null"},
      {"name": "glass", "type": "dielectric"}
    ],
    "shapes": [
      {"type": "rectangle", "material": "white", "center": [0, 0, 0], "u": [4, 0, 0], "v": [0, 0, -4]},
      {"type": "sphere", "material": "boundary", "medium": "fog", "center": [0, 1, 0], "radius": 1},
      {"type": "rectangle", "material": "white", "emission": 5, "center": [0, 3, 0], "u": [1, 0, 0], "v": [0, 0, 1]}
    ],
    "lights": [{"type": "point", "position": [0, 4, 0], "intensity": 10}]
  })");
}

using test::TempDir;

// Runs `load`, which must throw an InputError at `pointer` whose message contains `phrase`.
void ExpectInputError(const std::function<void()>& load, const std::string& file, const std::string& pointer,
                      const std::string& phrase) {
  try {
    load();
    ADD_FAILURE() << "accepted; expected an error at " << pointer << " saying " << phrase;
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.pointer(), pointer) << what;
    EXPECT_EQ(e.file(), file) << what;
    EXPECT_NE(what.find(file + ": " + (pointer.empty() ? "/" : pointer) + ": "), std::string::npos) << what;
    EXPECT_NE(what.find(phrase), std::string::npos) << "message lacks \"" << phrase << "\": " << what;
  }
}

void ExpectBad(const json& j, const std::string& pointer, const std::string& phrase) {
  ExpectInputError([&] { ParseScene(j, "bad.json", "."); }, "bad.json", pointer, phrase);
}

TEST(BadScene, BaseSceneIsValid) { EXPECT_NO_THROW(ParseScene(Base(), "bad.json", ".")); }

TEST(BadScene, WrongValueType) {
  json j = Base();
  j["shapes"][1]["radius"] = "1";
  ExpectBad(j, "/shapes/1/radius", "expected a number, got a string");
  j = Base();
  j["shapes"] = json::object();
  ExpectBad(j, "/shapes", "expected an array");
  j = Base();
  j["camera"]["eye"] = {0, 1};
  ExpectBad(j, "/camera/eye", "array of 3 numbers");
}

TEST(BadScene, UnknownTopLevelKey) {
  json j = Base();
  j["shapse"] = json::array();
  ExpectBad(j, "/shapse", "unknown key \"shapse\"");
}

TEST(BadScene, UnknownKeyInShapeListsAllowedKeys) {
  json j = Base();
  j["shapes"][1]["radus"] = 1;
  ExpectBad(j, "/shapes/1/radus", "allowed keys here:");
  try {
    ParseScene(j, "bad.json", ".");
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("\"radius\""), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("\"center\""), std::string::npos) << e.what();
  }
}

TEST(BadScene, KeyOfAnotherTypeIsUnknown) {
  json j = Base();
  j["materials"][2]["reflectance"] = 0.5;  // dielectric
  ExpectBad(j, "/materials/2/reflectance", "unknown key");
  j = Base();
  j["shapes"][1]["transform"] = json::object();  // spheres take no transform
  ExpectBad(j, "/shapes/1/transform", "unknown key");
  j = Base();
  j["lights"][0]["cone_degrees"] = 30;  // point light
  ExpectBad(j, "/lights/0/cone_degrees", "unknown key");
}

TEST(BadScene, MediumCoefficients) {
  json j = Base();
  j["media"][0]["sigma_a"] = {0.1, -0.2, 0.1};
  ExpectBad(j, "/media/0/sigma_a", "non-negative");
  j = Base();
  j["media"][0] = json::parse(R"({"name": "fog", "sigma_t": 1, "albedo": [0.5, 1.01, 0.5]})");
  ExpectBad(j, "/media/0/albedo", "albedo components must be in [0, 1]");
  j = Base();
  j["media"][0]["sigma_t"] = 2;
  ExpectBad(j, "/media/0/sigma_t", "mixes the two forms");
  j = Base();
  j["media"][0] = json::parse(R"({"name": "fog", "sigma_a": 1, "albedo": 0.5})");
  ExpectBad(j, "/media/0/albedo", "either \"sigma_a\" and \"sigma_s\", or \"sigma_t\" and \"albedo\"");
  j = Base();
  j["media"][0] = json::parse(R"({"name": "fog", "g": 0.5})");
  ExpectBad(j, "/media/0", "needs either");
  j = Base();
  j["media"][0].erase("sigma_s");
  ExpectBad(j, "/media/0/sigma_s", "go together");
  j = Base();
  j["media"][0]["scale"] = 0;
  ExpectBad(j, "/media/0/scale", "> 0");
}

TEST(BadScene, PhaseAsymmetry) {
  json j = Base();
  j["media"][0]["g"] = 1;
  ExpectBad(j, "/media/0/g", "|g| must be < 1");
  j["media"][0]["g"] = -1.2;
  ExpectBad(j, "/media/0/g", "|g| must be < 1");
}

TEST(BadScene, MissingMeshFileNamesTheResolvedPath) {
  TempDir dir;
  json j = Base();
  j["shapes"].push_back(json::parse(R"({"type": "mesh", "file": "meshes/nope.obj", "material": "white"})"));
  const std::string path = dir.Write("scene.json", j.dump(2));
  ExpectInputError([&] { LoadScene(path); }, path, "/shapes/3/file",
                   "not found: " + (fs::path(dir.str()) / "meshes" / "nope.obj").string());
}

TEST(BadScene, UnreadableMeshFile) {
  TempDir dir;
  dir.Write("garbage.obj", "this is not a mesh\n");
  json j = Base();
  j["shapes"].push_back(json::parse(R"({"type": "mesh", "file": "garbage.obj", "material": "white"})"));
  ExpectInputError([&] { ParseScene(j, "bad.json", dir.str()); }, "bad.json", "/shapes/3/file",
                   "cannot load mesh");
}

TEST(BadScene, InfinityFrom1e999) {
  // nlohmann refuses an overflowing literal while parsing: no ParseScene on a
  // DOM is possible, so LoadScene must locate the number itself.
  const std::string text = R"({"description": "x", "camera": {},
  "shapes": [{"type": "sphere"}, {"type": "sphere", "radius": 1e999}]})";
  EXPECT_THROW(json::parse(text), nlohmann::json::out_of_range);
  TempDir dir;
  const std::string path = dir.Write("scene.json", text);
  ExpectInputError([&] { LoadScene(path); }, path, "/shapes/1/radius", "expected a finite number, got 1e999");
  ExpectInputError([&] { LoadScene(path); }, path, "/shapes/1/radius", "line 2, column 63");
}

TEST(BadScene, NonPositiveRadius) {
  json j = Base();
  j["shapes"][1]["radius"] = 0;
  ExpectBad(j, "/shapes/1/radius", "expected a number > 0");
  j["shapes"][1]["radius"] = -1;
  ExpectBad(j, "/shapes/1/radius", "expected a number > 0");
}

TEST(BadScene, MediumRules) {
  json j = Base();
  j["shapes"][0]["medium"] = "fog";
  j["shapes"][0]["material"] = "glass";
  ExpectBad(j, "/shapes/0/medium", "a medium needs a closed surface; this rectangle is open");
  j = Base();
  j["shapes"][1]["material"] = "white";
  ExpectBad(j, "/shapes/1/medium", "an opaque surface hides its interior medium");
  j = Base();
  j["shapes"][1].erase("medium");
  ExpectBad(j, "/shapes/1/material", "a null boundary without a medium has no effect");
}

TEST(BadScene, OpenMeshWithMedium) {
  TempDir dir;
  dir.Write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  json j = Base();
  j["shapes"].push_back(
      json::parse(R"({"type": "mesh", "file": "tri.obj", "material": "glass", "medium": "fog"})"));
  ExpectInputError([&] { ParseScene(j, "bad.json", dir.str()); }, "bad.json", "/shapes/3/medium",
                   "this mesh is open");
}

TEST(BadScene, UnknownNamesListTheKnownOnes) {
  json j = Base();
  j["shapes"][0]["material"] = "whit";
  ExpectBad(j, "/shapes/0/material", "unknown material \"whit\"; known: \"white\", \"boundary\", \"glass\"");
  j = Base();
  j["shapes"][1]["medium"] = "smoke";
  ExpectBad(j, "/shapes/1/medium", "unknown medium \"smoke\"; known: \"fog\"");
  j = Base();
  j["camera_medium"] = "smoke";
  ExpectBad(j, "/camera_medium", "unknown medium \"smoke\"");
  j = Base();
  j.erase("media");
  ExpectBad(j, "/shapes/1/medium", "no medium is defined");
}

TEST(BadScene, DuplicateNames) {
  json j = Base();
  j["media"].push_back(json::parse(R"({"name": "fog", "sigma_t": 1, "albedo": 0.5})"));
  ExpectBad(j, "/media/1/name", "duplicate medium name \"fog\" (first defined at /media/0)");
  j = Base();
  j["materials"].push_back(json::parse(R"({"name": "glass", "type": "mirror"})"));
  ExpectBad(j, "/materials/3/name", "duplicate material name");
}

TEST(BadScene, Camera) {
  json j = Base();
  j["camera"]["fov"] = 180;
  ExpectBad(j, "/camera/fov", "fov must be in (0, 180)");
  j["camera"]["fov"] = 0;
  ExpectBad(j, "/camera/fov", "fov must be in (0, 180)");
  j = Base();
  j["camera"]["target"] = {0, 1, 5};
  ExpectBad(j, "/camera/target", "target equals eye");
  j = Base();
  j["camera"]["up"] = {0, 0, -3};
  ExpectBad(j, "/camera/up", "parallel to the view direction");
  j = Base();
  j["camera"]["type"] = "orthographic";
  ExpectBad(j, "/camera/fov", "an orthographic camera has no fov");
  j["camera"].erase("fov");
  ExpectBad(j, "/camera/extent", "required key is missing");
  j["camera"]["extent"] = -2;
  ExpectBad(j, "/camera/extent", "> 0");
  j = Base();
  j["camera"]["type"] = "flux_meter";
  ExpectBad(j, "/camera/fov", "a flux meter has no fov");
  j = Base();
  j["camera"]["type"] = "fisheye";
  ExpectBad(j, "/camera/type", "unknown value \"fisheye\"");
  j = Base();
  j["camera"]["fov_axis"] = "diagonal";
  ExpectBad(j, "/camera/fov_axis", "expected one of \"vertical\", \"horizontal\"");
  j = Base();
  j.erase("camera");
  ExpectBad(j, "/camera", "required key is missing");
}

TEST(BadScene, Resolution) {
  json j = Base();
  j["camera"]["resolution"] = {32.5, 24};
  ExpectBad(j, "/camera/resolution/0", "expected an integer, got 32.5");
  j["camera"]["resolution"] = {32, 24.0};
  ExpectBad(j, "/camera/resolution/1", "expected an integer");
  j["camera"]["resolution"] = {0, 24};
  ExpectBad(j, "/camera/resolution/0", "[1, 16384]");
  j["camera"]["resolution"] = {32, 16385};
  ExpectBad(j, "/camera/resolution/1", "[1, 16384]");
  j["camera"]["resolution"] = {32, -5};
  ExpectBad(j, "/camera/resolution/1", "[1, 16384]");
  j["camera"]["resolution"] = {32};
  ExpectBad(j, "/camera/resolution", "[width, height]");
  j["camera"].erase("resolution");
  ExpectBad(j, "/camera/resolution", "required key is missing");
}

TEST(BadScene, Description) {
  json j = Base();
  j.erase("description");
  ExpectBad(j, "/description", "required key is missing");
  j["description"] = "";
  ExpectBad(j, "/description", "say what the scene is for");
}

TEST(BadScene, NoLightAtAll) {
  json j = Base();
  j.erase("lights");
  j["shapes"][2].erase("emission");
  ExpectBad(j, "", "the scene has no light");
  // Black emission is no light either.
  j["shapes"][2]["emission"] = 0;
  ExpectBad(j, "", "the scene has no light");
}

TEST(BadScene, InvalidJsonSyntaxGivesLineAndColumn) {
  TempDir dir;
  const std::string path = dir.Write("scene.json", "{\n  \"description\": \"x\",\n  \"camera\": {,}\n}\n");
  ExpectInputError([&] { LoadScene(path); }, path, "", "invalid JSON at line 3, column 14");
  ExpectInputError([&] { LoadScene(dir.str() + "/missing.json"); }, dir.str() + "/missing.json", "",
                   "cannot open file");
}

TEST(BadScene, SpotLights) {
  json j = Base();
  j["lights"][0] = json::parse(R"({"type": "spot", "position": [0, 4, 0], "target": [0, 0, 0], "intensity": 1,
                                   "cone_degrees": 20, "falloff_degrees": 25})");
  ExpectBad(j, "/lights/0/falloff_degrees", "falloff_degrees must be <= cone_degrees");
  j["lights"][0]["falloff_degrees"] = 10;
  j["lights"][0]["cone_degrees"] = 95;
  ExpectBad(j, "/lights/0/cone_degrees", "cone_degrees must be in (0, 90]");
  j["lights"][0]["cone_degrees"] = 30;
  j["lights"][0]["target"] = {0, 4, 0};
  ExpectBad(j, "/lights/0/target", "target equals position");
  j["lights"][0]["target"] = {0, 0, 0};
  j["lights"][0].erase("intensity");
  ExpectBad(j, "/lights/0/intensity", "required key is missing");
}

TEST(BadScene, OtherLights) {
  json j = Base();
  j["lights"][0] = json::parse(R"({"type": "directional", "direction": [0, 0, 0], "irradiance": 1})");
  ExpectBad(j, "/lights/0/direction", "direction must be non-zero");
  j["lights"][0] = json::parse(R"({"type": "laser"})");
  ExpectBad(j, "/lights/0/type", "unknown value \"laser\"");
  j["lights"][0] = json::parse(R"({"type": "point", "position": [0, 4, 0], "intensity": [1, -1, 1]})");
  ExpectBad(j, "/lights/0/intensity", "non-negative");
}

TEST(BadScene, Materials) {
  json j = Base();
  j["materials"][0]["reflectance"] = {0.5, 1.2, 0.5};
  ExpectBad(j, "/materials/0/reflectance", "reflectance components must be <= 1");
  j = Base();
  j["materials"][0]["type"] = "plastic";
  ExpectBad(j, "/materials/0/type", "unknown value \"plastic\"");
  j = Base();
  j["materials"][2]["ior"] = 0;
  ExpectBad(j, "/materials/2/ior", "> 0");
  j = Base();
  j["materials"][0].erase("name");
  ExpectBad(j, "/materials/0/name", "required key is missing");
}

TEST(BadScene, ShapeGeometry) {
  json j = Base();
  j["shapes"][0]["v"] = {8, 0, 0};
  ExpectBad(j, "/shapes/0/v", "not parallel");
  j = Base();
  j["shapes"][0] = json::parse(R"({"type": "box", "material": "white", "min": [0, 0, 0], "max": [1, 0, 1]})");
  ExpectBad(j, "/shapes/0/max", "max must exceed min on every axis; on y");
  j = Base();
  j["shapes"][0]["type"] = "torus";
  ExpectBad(j, "/shapes/0/type", "unknown value \"torus\"");
  j = Base();
  j["shapes"] = json::array();
  ExpectBad(j, "/shapes", "at least one shape");
  j = Base();
  j["shapes"][0]["emission_side"] = "back";
  ExpectBad(j, "/shapes/0/emission_side", "only meaningful together with \"emission\"");
  j = Base();
  j["shapes"][2]["emission_side"] = "up";
  ExpectBad(j, "/shapes/2/emission_side", "expected one of \"front\", \"back\"");
}

TEST(BadScene, Transforms) {
  json j = Base();
  j["shapes"][0] = json::parse(R"({"type": "box", "material": "white", "min": [0, 0, 0], "max": [1, 1, 1],
                                   "transform": {"scale": [1, 0, 1]}})");
  ExpectBad(j, "/shapes/0/transform/scale", "non-zero");
  j["shapes"][0]["transform"] = json::parse(R"({"rotate": [{"axis": [0, 1, 0], "degrees": 10},
                                                           {"axis": [0, 0, 0], "degrees": 10}]})");
  ExpectBad(j, "/shapes/0/transform/rotate/1/axis", "must be non-zero");
  j["shapes"][0]["transform"] = json::parse(R"({"rotate": {"axis": [0, 1, 0], "angle": 10}})");
  ExpectBad(j, "/shapes/0/transform/rotate/angle", "unknown key \"angle\"");
  j["shapes"][0]["transform"] = json::parse(R"({"rotate": 90})");
  ExpectBad(j, "/shapes/0/transform/rotate", "expected an object");
  j["shapes"][0]["transform"] = json::parse(R"({"translate": [1, 2, 3], "shear": 1})");
  ExpectBad(j, "/shapes/0/transform/shear", "unknown key");
}

}  // namespace
}  // namespace haze

namespace haze {
namespace {

TEST(BadScene, DirectionalLightInsideASpaceFillingMedium) {
  json j = Base();
  j["camera_medium"] = "fog";
  j["lights"].push_back({{"type", "directional"}, {"direction", {0, -1, 0}}, {"irradiance", 1}});
  ExpectBad(j, "/lights/1/type", "cannot shine through \"camera_medium\"");
  // A medium without extinction attenuates nothing: allowed.
  j["media"].push_back({{"name", "vacuum_like"}, {"sigma_a", 0}, {"sigma_s", 0}});
  j["camera_medium"] = "vacuum_like";
  EXPECT_NO_THROW(ParseScene(j, "bad.json", "."));
}

}  // namespace
}  // namespace haze
