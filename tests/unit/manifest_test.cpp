// Experiment manifests: parsing, sweep expansion (cartesian and zipped, per
// method applicability), stable job ids, scene overrides, and the corpus of
// bad manifests in tests/data/bad/manifests (each refused with its pointer).
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "engine/util/json_params.h"
#include "jobs/manifest.h"
#include "tests/common/temp_dir.h"

namespace haze {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

const std::string kScene = std::string(HAZE_SOURCE_DIR) + "/configs/scenes/translucent_sphere.json";

class ManifestTest : public ::testing::Test {
 protected:
  std::string Write(const json& manifest) {
    const std::string path = (dir_.path() / (std::to_string(count_++) + ".manifest.json")).string();
    std::ofstream(path) << manifest.dump(2);
    return path;
  }
  json Base() const {
    return {
        {"scenes", {{{"id", "sphere"}, {"file", kScene}, {"overrides", {{"/camera/resolution", {8, 8}}}}}}},
        {"methods", {{{"id", "vp"}, {"integrator", "volpath"}}, {{"id", "bd"}, {"integrator", "bdpt"}}}},
        {"budget", {{"passes", 4}}}};
  }
  std::vector<std::string> Ids(const json& manifest, const std::string& only = "") {
    const Manifest m = LoadManifest(Write(manifest));
    std::vector<std::string> ids;
    for (const ExperimentJob& j : ExpandManifest(m, only)) ids.push_back(j.id);
    return ids;
  }
  test::TempDir dir_;
  int count_ = 0;
};

TEST_F(ManifestTest, DefaultsAndGeometricCheckpoints) {
  const Manifest m = LoadManifest(Write(Base()));
  EXPECT_EQ(m.seeds, (std::vector<uint64_t>{1}));
  EXPECT_EQ(m.checkpoints.passes, (std::vector<int64_t>{1, 2}));  // geometric 1, 2 below the 4-pass budget
  EXPECT_EQ(m.reference.integrator, "volpath");
  json timed = Base();
  timed["budget"] = {{"seconds", 8}};
  timed["checkpoints"] = {{"geometric", {{"first", 1}, {"factor", 2}}}};
  EXPECT_EQ(LoadManifest(Write(timed)).checkpoints.seconds, (std::vector<double>{1, 2, 4}));
}

TEST_F(ManifestTest, CartesianSweepOrderAndIdsAreStable) {
  json m = Base();
  m["seeds"] = {7, 3};
  m["sweeps"] = {
      {{"axes", {{"scene:/media/milky/albedo", {0.5, 0.9}}, {"param:mis", {"power", "balance"}}}}}};
  const std::vector<std::string> expected = {
      // scene point outermost, then method, method point, seed; volpath has no "mis": its axis collapses
      "sphere.vp.albedo=0.5.s7",
      "sphere.vp.albedo=0.5.s3",
      "sphere.bd.albedo=0.5.mis=power.s7",
      "sphere.bd.albedo=0.5.mis=power.s3",
      "sphere.bd.albedo=0.5.mis=balance.s7",
      "sphere.bd.albedo=0.5.mis=balance.s3",
      "sphere.vp.albedo=0.9.s7",
      "sphere.vp.albedo=0.9.s3",
      "sphere.bd.albedo=0.9.mis=power.s7",
      "sphere.bd.albedo=0.9.mis=power.s3",
      "sphere.bd.albedo=0.9.mis=balance.s7",
      "sphere.bd.albedo=0.9.mis=balance.s3"};
  EXPECT_EQ(Ids(m), expected);
  EXPECT_EQ(Ids(m), expected);  // same manifest, same list
  EXPECT_EQ(Ids(m, "*.bd.*balance.s3"), (std::vector<std::string>{"sphere.bd.albedo=0.5.mis=balance.s3",
                                                                  "sphere.bd.albedo=0.9.mis=balance.s3"}));
}

TEST_F(ManifestTest, ZippedAxesStayTogether) {
  json m = Base();
  m["methods"] = {{{"id", "vp"}, {"integrator", "volpath"}}};
  m["sweeps"] = {
      {{"zip", true}, {"axes", {{"param:max_order", {1, 2, 3}}, {"scene:/media/milky/g", {0.0, 0.3, 0.6}}}}}};
  const Manifest man = LoadManifest(Write(m));
  const auto jobs = ExpandManifest(man);
  ASSERT_EQ(jobs.size(), 3u);
  EXPECT_EQ(jobs[1].id, "sphere.vp.g=0.3.max_order=2.s1");
  EXPECT_EQ(jobs[1].params.at("max_order"), "2");
  EXPECT_DOUBLE_EQ(jobs[1].scene_json["media"][0]["g"].get<double>(), 0.3);
  EXPECT_EQ(jobs[1].scene_sweep.at("g"), 0.3);
  EXPECT_EQ(jobs[1].method_sweep.at("max_order"), 2);
}

TEST_F(ManifestTest, ZippedMixedAxesKeepPairsForMethodsWithoutTheParameter) {
  json m = Base();  // volpath lacks "mis": it sees the scene values alone, once each
  m["sweeps"] = {
      {{"zip", true}, {"axes", {{"param:mis", {"power", "balance"}}, {"scene:/media/milky/g", {0.1, 0.2}}}}}};
  EXPECT_EQ(Ids(m), (std::vector<std::string>{"sphere.vp.g=0.1.s1", "sphere.bd.g=0.1.mis=power.s1",
                                              "sphere.vp.g=0.2.s1", "sphere.bd.g=0.2.mis=balance.s1"}));
}

TEST_F(ManifestTest, NamedAxesAndTwoBlocksMultiply) {
  json m = Base();
  m["methods"] = {{{"id", "vp"}, {"integrator", "volpath"}}};
  m["sweeps"] = {{{"axes", {{"scene:/media/milky/g", {{"name", "aniso"}, {"values", {0.0, 0.5}}}}}}},
                 {{"axes", {{"param:rr_depth", {1, 5}}}}}};
  EXPECT_EQ(Ids(m), (std::vector<std::string>{
                        "sphere.vp.aniso=0.0.rr_depth=1.s1", "sphere.vp.aniso=0.0.rr_depth=5.s1",
                        "sphere.vp.aniso=0.5.rr_depth=1.s1", "sphere.vp.aniso=0.5.rr_depth=5.s1"}));
}

TEST(SceneOverride, AlbedoOnASigmaForm) {
  json scene = {{"media", {{{"name", "m"}, {"sigma_a", {1, 2, 3}}, {"sigma_s", 3}, {"scale", 2}}}}};
  ApplySceneOverride(scene, "/media/m/albedo", 0.9, "f", "/w");
  const json& medium = scene["media"][0];
  EXPECT_FALSE(medium.contains("sigma_a"));
  EXPECT_FALSE(medium.contains("scale"));
  EXPECT_EQ(medium["sigma_t"], json({8, 10, 12}));  // 2 * (sigma_a + sigma_s), kept
  EXPECT_EQ(medium["albedo"], 0.9);
  ApplySceneOverride(scene, "/media/0/g", 0.25, "f", "/w");  // index works too, and new keys may be set
  EXPECT_EQ(scene["media"][0]["g"], 0.25);
  try {
    ApplySceneOverride(scene, "/lights/0", 1, "manifest.json", "/scenes/0/overrides");
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "manifest.json");
    EXPECT_EQ(e.pointer(), "/scenes/0/overrides");
    EXPECT_NE(std::string(e.what()).find("\"lights\""), std::string::npos) << e.what();
  }
}

TEST(BadManifests, EachIsRefusedWithItsPointerAndMessage) {
  const fs::path dir = fs::path(HAZE_SOURCE_DIR) / "tests/data/bad/manifests";
  json expected;
  std::ifstream(dir / "expected.json") >> expected;
  int checked = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().stem().string();
    if (name == "expected") continue;
    SCOPED_TRACE(name);
    ASSERT_TRUE(expected.contains(name)) << "add an expectation for " << name << " to expected.json";
    const json& want = expected[name];
    try {
      const Manifest m = LoadManifest(entry.path().string());
      ExpandManifest(m);
      ADD_FAILURE() << "accepted";
    } catch (const InputError& e) {
      const bool names_scene_file = name == "missing_scene_file";  // the error is the scene file's own
      if (!names_scene_file) {
        EXPECT_EQ(e.file(), entry.path().string());
      }
      EXPECT_EQ(e.pointer(), want["pointer"].get<std::string>()) << e.what();
      EXPECT_NE(std::string(e.what()).find(want["message"].get<std::string>()), std::string::npos)
          << e.what();
    }
    ++checked;
  }
  EXPECT_EQ(checked + 1, int(expected.size()));  // every expectation has its file (and "_what")
}

TEST(ShippedManifests, AllExpandWithoutErrors) {
  int checked = 0;
  for (const char* folder : {"configs/experiments", "configs/nightly", "configs/bench"}) {
    const fs::path dir = fs::path(HAZE_SOURCE_DIR) / folder;
    if (!fs::exists(dir)) continue;
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.path().extension() != ".json") continue;
      SCOPED_TRACE(entry.path().string());
      const Manifest m = LoadManifest(entry.path().string());
      EXPECT_FALSE(ExpandManifest(m).empty());
      ++checked;
    }
  }
  EXPECT_GE(checked, 3);  // quickstart, stability, nightly convergence at least
}

}  // namespace
}  // namespace haze
