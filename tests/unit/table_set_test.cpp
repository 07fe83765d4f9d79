// The tables stage: one table per distinct (source, albedo, g, extent),
// shared between channels and media, extents from the media's chords, a
// second job served from the cache, and media the tables cannot describe
// refused.
#include "mstables/table_set.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/common/temp_dir.h"

namespace haze {
namespace {

std::unique_ptr<Scene> TwoMediaScene(const std::string& milk_sigma_a) {
  const std::string text = R"({
    "description": "table set",
    "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov": 30, "resolution": [4, 4]},
    "media": [{"name": "milk", "sigma_a": )" +
                           milk_sigma_a + R"(, "sigma_s": [1, 2, 3], "g": 0.2},
              {"name": "smoke", "sigma_a": 0.5, "sigma_s": 0.5, "g": 0},
              {"name": "smoke2", "sigma_a": 0.5, "sigma_s": 0.5, "g": 0}],
    "materials": [{"name": "boundary", "type": "null"}, {"name": "lamp", "type": "diffuse", "reflectance": 0}],
    "shapes": [
      {"type": "sphere", "center": [0, 0, 0], "radius": 0.5, "material": "boundary", "medium": "milk"},
      {"type": "box", "min": [1, 0, 0], "max": [2, 2, 2], "material": "boundary", "medium": "smoke"},
      {"type": "box", "min": [-2, 0, 0], "max": [-1, 2, 2], "material": "boundary", "medium": "smoke2"},
      {"type": "rectangle", "center": [0, 3, 0], "u": [1, 0, 0], "v": [0, 0, 1], "material": "lamp", "emission": 1}
    ]
  })";
  return ParseScene(nlohmann::json::parse(text), "<table set test>", ".");
}

TableOptions SmallTables() {
  TableOptions o;
  o.photons = 1024;
  o.grid.n_rho = 6;
  o.grid.n_z = 12;
  o.grid.n_cos = 4;
  o.grid.n_phi = 2;
  return o;
}

TEST(TableSet, SharesTablesAndFollowsTheChords) {
  test::TempDir dir;
  const auto scene = TwoMediaScene("[0.1, 0.1, 0.1]");
  EXPECT_NEAR(MediumChord(*scene, 0), std::sqrt(3.0), 1e-9);  // the sphere's bounds: a unit cube
  EXPECT_NEAR(MediumChord(*scene, 1), 3.0, 1e-9);             // the 1 x 2 x 2 box
  TableCache cache(dir.str());
  const TableSet first(*scene, SmallTables(), cache);
  // milk: three channel albedos; smoke and smoke2 (equal media, equal
  // chords) share one gray table: 4 definitions, point and segment each.
  EXPECT_EQ(first.num_tables(), 8);
  EXPECT_EQ(first.tables_built(), 8);
  const MediumTables& smoke = first.ForMedium(1);
  EXPECT_EQ(smoke.point[0], smoke.point[2]);
  EXPECT_EQ(smoke.point[0], first.ForMedium(2).point[0]);
  EXPECT_NE(first.ForMedium(0).point[0], first.ForMedium(0).point[1]);
  EXPECT_NE(smoke.point[0], smoke.segment[0]);
  // Extents: chord * sigma_t rounded up (milk red: 1.73 * 1.1 = 1.9 -> 2;
  // blue: 1.73 * 3.1 = 5.4 -> 6; smoke: 3 * 1 -> 3).
  EXPECT_EQ(first.ForMedium(0).point[0]->definition().grid.extent, 2.0);
  EXPECT_EQ(first.ForMedium(0).point[2]->definition().grid.extent, 6.0);
  EXPECT_EQ(smoke.point[0]->definition().grid.extent, 3.0);
  EXPECT_EQ(smoke.point[0]->definition().source, SourceType::kPoint);
  EXPECT_EQ(smoke.segment[0]->definition().source, SourceType::kSegment);
  // A second job loads every table from the cache, with the same values.
  const TableSet second(*scene, SmallTables(), cache);
  EXPECT_EQ(second.tables_loaded(), 8);
  EXPECT_EQ(second.tables_built(), 0);
  EXPECT_EQ(second.ForMedium(0).segment[1]->values(), first.ForMedium(0).segment[1]->values());
}

TEST(TableSet, RefusesMediaWithoutAbsorption) {
  test::TempDir dir;
  const auto scene = TwoMediaScene("[0.1, 0, 0.1]");
  TableCache cache(dir.str());
  try {
    TableSet set(*scene, SmallTables(), cache);
    FAIL() << "expected a refusal";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("milk"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("channel 1"), std::string::npos) << e.what();
  }
}

TEST(TableSet, ExtentStopsAtSixteenDiffusionLengths) {
  // albedo 0.5, g 0: 1 / sigma_tr = 1 / sqrt(1.5) = 0.816 mfp -> 13.1 -> 16.
  EXPECT_EQ(TableExtent(150, 0.5, 0.0), 16.0);
  EXPECT_EQ(TableExtent(10, 0.5, 0.0), 12.0);  // the chord, when shorter
  // albedo 0.99, g 0.7: 1 / sigma_tr = 10.4 mfp -> 167: the 150-mfp chord.
  EXPECT_EQ(TableExtent(150, 0.99, 0.7), 192.0);
}

TEST(TableSet, RoundedExtentLadder) {
  EXPECT_EQ(RoundedExtent(0.01), 1.0);
  EXPECT_EQ(RoundedExtent(1.0), 1.0);
  EXPECT_EQ(RoundedExtent(1.2), 1.5);
  EXPECT_EQ(RoundedExtent(1.6), 2.0);
  EXPECT_EQ(RoundedExtent(2.5), 3.0);
  EXPECT_EQ(RoundedExtent(100), 128.0);
  EXPECT_EQ(RoundedExtent(1e9), 256.0);
}

}  // namespace
}  // namespace haze
