// Scenes, fixtures and comparisons shared by the table methods' tests
// (vrl_ms_test.cpp, upbp_ms_test.cpp).
#pragma once

#include <cmath>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "integrators/common/ms_tables.h"
#include "mstables/table_builder.h"
#include "tests/physics/render_helpers.h"

namespace haze::test {

/// The index-matched translucent sphere of configs/scenes at 16 x 16 with a
/// chromatic, lower-albedo medium (per-channel tables; every order converges).
inline std::string ChromaticSphere() {
  std::ifstream in(std::string(HAZE_SOURCE_DIR) + "/configs/scenes/translucent_sphere.json");
  nlohmann::json j = nlohmann::json::parse(in);
  j["camera"]["resolution"] = {16, 16};
  j["media"][0] = {{"name", "milky"}, {"sigma_a", {0.6, 0.9, 1.2}}, {"sigma_s", {1.4, 1.8, 2.2}}, {"g", 0.3}};
  return j.dump();
}

/// The same sphere (radius 0.79) at 16 x 16, gray albedo 0.99, g = 0, radius
/// `radius_mfp` mean free paths, index-matched (material "boundary" is
/// null) or behind glass of IOR 1.5.
inline std::string DenseSphere(double radius_mfp, bool glass = false) {
  std::ifstream in(std::string(HAZE_SOURCE_DIR) + "/configs/scenes/translucent_sphere.json");
  nlohmann::json j = nlohmann::json::parse(in);
  j["camera"]["resolution"] = {16, 16};
  j["media"][0] = {{"name", "milky"}, {"sigma_t", radius_mfp / 0.79}, {"albedo", 0.99}, {"g", 0.0}};
  if (glass)
    for (auto& m : j["materials"])
      if (m["type"] == "null") m = {{"name", m["name"]}, {"type", "dielectric"}, {"ior", 1.5}};
  return j.dump();
}

/// An infinite medium (albedo 0.8, g = 0.3, sigma_t = 1): the camera's
/// medium fills space, a null sphere of the same medium only sets the
/// tables' extent (radius 5: 24 mfp). A small one-sided lamp 2.5 mfp ahead
/// of the camera is the only surface; light absorbed by it is the only thing
/// the tables do not know of.
inline std::string InfiniteMedium(double emission) {
  return R"({
  "description": "camera and lamp inside an infinite medium",
  "camera": {"eye": [0, 0, 0], "target": [0, 0, 1], "fov": 50, "resolution": [8, 8]},
  "camera_medium": "milk",
  "media": [{"name": "milk", "sigma_a": 0.2, "sigma_s": 0.8, "g": 0.3}],
  "materials": [{"name": "boundary", "type": "null"}, {"name": "lamp", "type": "diffuse", "reflectance": 0}],
  "shapes": [
    {"type": "sphere", "center": [0, 0, 0], "radius": 5, "material": "boundary", "medium": "milk"},
    {"type": "rectangle", "center": [0.6, 0.3, 2.5], "u": [0.3, 0, 0], "v": [0, -0.3, 0], "material": "lamp",
     "emission": )" +
         std::to_string(emission) + R"(}
  ]
})";
}

/// Green over the dense sphere's central 4 x 4 pixels, where the tests
/// compare orders >= 3.
inline Estimate SphereCentre(const Film& film, int layer) { return RegionMean(film, layer, 1, 6, 6, 10, 10); }

/// A table method's orders >= 3 on the dense sphere against volpath's.
struct TableBias {
  Estimate method, volpath;
  double RelativeBias() const { return method.mean / volpath.mean - 1; }
  double RelativeError() const { return std::hypot(method.se, volpath.se) / volpath.mean; }
};

/// volpath's order.3plus on SphereCentre (its pixels are independent).
inline Estimate VolPathOrdersAboveTwo(const std::string& scene) {
  const Rendered vp = Render(scene, "volpath", 6000, {}, 810);
  return SphereCentre(vp.film, vp.film.layout().OrderLayer(3));
}

/// One small table of `source` type in optical units (albedo 0.8, g = 0.3,
/// orders >= 3, extent 8 mfp) for the camera-side estimators' tests.
template <SourceType source>
class MsTableFixture : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    TableDefinition def;
    def.source = source;
    def.albedo = 0.8;
    def.g = 0.3;
    def.min_order = 3;
    def.photons = 1 << 14;
    def.grid = SmallGrid();
    def.grid.extent = 8;
    table_ = new MsTable(BuildTable(def));
  }
  static void TearDownTestSuite() {
    delete table_;
    table_ = nullptr;
  }
  /// All three channels share the table, scaled to `sigma_t`.
  static MsMediumTables Tables(double sigma_t) {
    MsMediumTables t;
    t.table = {table_, table_, table_};
    t.sigma_t = RGB(sigma_t);
    t.shared = true;
    return t;
  }
  inline static MsTable* table_ = nullptr;
};

}  // namespace haze::test
