// Unit tests of the half-space gain file (mstables/gain_file.h) and its
// place in the table cache: round trip, keys, damage detected, damaged
// entries traced again, and a TableSet whose second job loads its gains.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/scene/scene.h"
#include "engine/util/hash.h"
#include "mstables/gain_file.h"
#include "mstables/table_cache.h"
#include "mstables/table_set.h"
#include "tests/common/log_capture.h"
#include "tests/common/temp_dir.h"

namespace haze {
namespace {

namespace fs = std::filesystem;
using test::LogCapture;
using test::TempDir;

// A few milliseconds to trace.
HalfspaceGainDefinition SmallGain() {
  HalfspaceGainDefinition def;
  def.albedo = 0.9;
  def.g = 0.3;
  def.eta = 1.5;
  def.extent = 8;
  def.n_depth = 8;
  def.n_mu = 6;
  def.photons = 4096;
  return def;
}

// A gain document with a valid checksum, as WriteGainFile computes it.
std::string WithChecksum(const std::string& text) {
  nlohmann::json doc = nlohmann::json::parse(text);
  doc["xxh64"] = Hex64(Xxh64(doc.dump()));
  return doc.dump();
}

TEST(GainFile, RoundTripGivesIdenticalValues) {
  TempDir dir;
  const HalfspaceGain gain(SmallGain());
  const std::string path = (dir.path() / "g.json").string();
  WriteGainFile(path, gain);
  const HalfspaceGain read = ReadGainFile(path);
  EXPECT_EQ(read.values(), gain.values());
  EXPECT_EQ(GainKey(read.definition()), GainKey(gain.definition()));
  EXPECT_EQ(read.relative_error(), gain.relative_error());
  for (double depth : {0.0, 0.3, 2.0, 7.5})
    for (double mu : {-0.9, 0.0, 0.6}) EXPECT_EQ(read.Evaluate(depth, mu), gain.Evaluate(depth, mu));
  // Not vacuous: behind glass the gain is not 1 everywhere.
  double spread = 0;
  for (float v : gain.values()) spread = std::max(spread, std::abs(double(v) - 1));
  EXPECT_GT(spread, 0.05);
}

TEST(GainFile, ReflectedGainsRoundTripAndCountMoreLight) {
  // upbp_ms's variant (flights from a reflection tallied too): a flag of the
  // definition that survives the file, and more light near the boundary.
  TempDir dir;
  HalfspaceGainDefinition def = SmallGain();
  def.reflected = true;
  const HalfspaceGain gain(def), plain(SmallGain());
  const std::string path = (dir.path() / "r.json").string();
  WriteGainFile(path, gain);
  const HalfspaceGain read = ReadGainFile(path);
  EXPECT_TRUE(read.definition().reflected);
  EXPECT_EQ(read.values(), gain.values());
  EXPECT_EQ(GainKey(read.definition()), GainKey(def));
  // Same random numbers, more tallies: never less, and more in the shallowest cells.
  double shallow = 0, shallow_plain = 0;
  for (size_t i = 0; i < gain.values().size(); ++i) {
    EXPECT_GE(gain.values()[i], plain.values()[i] * (1 - 1e-6)) << "cell " << i;
    if (i < size_t(def.n_mu)) {
      shallow += gain.values()[i];
      shallow_plain += plain.values()[i];
    }
  }
  EXPECT_GT(shallow, 1.05 * shallow_plain);
}

TEST(GainFile, KeyChangesWithEveryDefiningField) {
  const HalfspaceGainDefinition base = SmallGain();
  std::vector<HalfspaceGainDefinition> variants(10, base);
  variants[0].albedo = 0.91;
  variants[1].g = 0.31;
  variants[2].min_order = 4;
  variants[3].eta = 1.33;
  variants[4].extent = 12;
  variants[5].n_depth = 9;
  variants[6].n_mu = 7;
  variants[7].photons = 8192;
  variants[8].seed = 2;
  variants[9].reflected = true;
  for (const HalfspaceGainDefinition& v : variants) EXPECT_NE(GainKey(v), GainKey(base));
  HalfspaceGainDefinition negative_zero = base;
  negative_zero.g = 0;
  HalfspaceGainDefinition zero = base;
  zero.g = -0.0;
  EXPECT_EQ(GainKey(negative_zero), GainKey(zero));
}

TEST(GainFile, DamageIsAnErrorNamingTheFile) {
  TempDir dir;
  const std::string path = (dir.path() / "g.json").string();
  WriteGainFile(path, HalfspaceGain(SmallGain()));
  const std::string good = test::ReadFileBytes(path);
  std::string digit = good;
  const size_t at = digit.find("\"gain\":[") + 9;
  digit[at] = digit[at] == '1' ? '2' : '1';
  std::string renamed = good;
  renamed.replace(renamed.find("\"albedo\""), 8, "\"albedX\"");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {digit, "checksum mismatch"},
      {renamed, "checksum mismatch"},
      {good.substr(0, good.size() / 2), "not JSON"},
      {"[1, 2]", "not a JSON object"},
      {R"({"format": "something-else"})", "not a haze half-space gain file"},
      {WithChecksum(R"({"definition": {"albedo": 0.9, "eta": 1.5, "extent": 8.0, "g": 0.3, "min_order": 3,
          "n_depth": 1e30, "n_mu": 6, "photons": 4096, "seed": 1}, "format": "haze-halfspace-gain-1",
          "gain": [1], "relative_error": 0, "seconds": 0})"),
       "\"n_depth\" is not an integer"},
      {WithChecksum(R"({"definition": {"albedo": 0.9, "eta": 1.5, "extent": 8.0, "g": 0.3, "min_order": 3,
          "n_depth": 1, "n_mu": 2, "photons": 4096, "seed": 1}, "format": "haze-halfspace-gain-1",
          "gain": [1], "relative_error": 0, "seconds": 0})"),
       "1 values for a 1 x 2 grid"},
      {"", "not JSON"}};
  for (const auto& [text, message] : cases) {
    std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
    try {
      ReadGainFile(path);
      ADD_FAILURE() << "read a damaged file: " << message;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(ReadGainFile((dir.path() / "absent.json").string()), std::runtime_error);
}

TEST(GainCache, TracesOnceThenLoadsAndRetracesADamagedEntry) {
  TempDir dir;
  TableCache cache(dir.str());
  const HalfspaceGainDefinition def = SmallGain();
  bool built = false;
  const HalfspaceGain first = cache.GetOrBuildGain(def, &built);
  EXPECT_TRUE(built);
  const std::string path = cache.GainPathFor(def);
  ASSERT_TRUE(fs::exists(path));
  EXPECT_EQ(fs::path(path).filename().string(), "gain-" + GainKey(def) + ".json");
  const HalfspaceGain second = cache.GetOrBuildGain(def, &built);
  EXPECT_FALSE(built);
  EXPECT_EQ(second.values(), first.values());

  std::ofstream(path, std::ios::binary | std::ios::trunc) << test::ReadFileBytes(path).substr(0, 100);
  LogCapture log;
  const HalfspaceGain again = cache.GetOrBuildGain(def, &built);
  EXPECT_TRUE(built);
  EXPECT_EQ(again.values(), first.values()) << "tracing is deterministic";
  EXPECT_NE(log.Text().find(path), std::string::npos) << log.Text();
  EXPECT_NO_THROW(ReadGainFile(path)) << "the entry is replaced";

  // A valid file of another gain in this one's place.
  HalfspaceGainDefinition other = def;
  other.eta = 1.33;
  cache.GetOrBuildGain(other);
  fs::copy_file(cache.GainPathFor(other), path, fs::copy_options::overwrite_existing);
  LogCapture log2;
  EXPECT_EQ(cache.GetOrBuildGain(def, &built).values(), first.values());
  EXPECT_TRUE(built);
  EXPECT_NE(log2.Text().find("different gain"), std::string::npos) << log2.Text();

  HalfspaceGainDefinition bad = def;
  bad.g = 1;
  EXPECT_THROW(cache.GetOrBuildGain(bad), std::invalid_argument) << "bad input is an error, not a miss";
}

TEST(GainCache, SecondTableSetLoadsItsGains) {
  TempDir dir;
  const std::unique_ptr<Scene> scene = ParseScene(nlohmann::json::parse(R"({
    "description": "a glass sphere of fog",
    "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov": 30, "resolution": [4, 4]},
    "media": [{"name": "fog", "sigma_a": 0.4, "sigma_s": 3.6, "g": 0.2}],
    "materials": [{"name": "glass", "type": "dielectric", "ior": 1.5},
                  {"name": "lamp", "type": "diffuse", "reflectance": 0}],
    "shapes": [
      {"type": "sphere", "center": [0, 0, 0], "radius": 0.5, "material": "glass", "medium": "fog"},
      {"type": "rectangle", "center": [0, 3, 0], "u": [1, 0, 0], "v": [0, 0, 1], "material": "lamp", "emission": 1}
    ]})"),
                                                  "<gain cache test>", ".");
  TableOptions options;
  options.photons = 4096;
  options.point_tables = false;
  options.halfspace_gains = true;
  options.grid.n_rho = 8;
  options.grid.n_z = 16;
  options.grid.n_cos = 4;
  options.grid.n_phi = 2;
  TableCache cache(dir.str());
  // vrl_ms's gains, then upbp_ms's (point tables, reflected flights tallied): each its own entry.
  for (bool reflected : {false, true}) {
    options.gains_reflected = reflected;
    options.point_tables = reflected;
    options.segment_tables = !reflected;
    LogCapture log;
    const TableSet first(*scene, options, cache), second(*scene, options, cache);
    ASSERT_EQ(first.gain_records().size(), 1u);  // one gray medium, one IOR
    ASSERT_EQ(second.gain_records().size(), 1u);
    EXPECT_TRUE(first.gain_records()[0].built) << "reflected " << reflected;
    EXPECT_FALSE(second.gain_records()[0].built) << "reflected " << reflected;
    EXPECT_EQ(second.gain_records()[0].definition.reflected, reflected);
    EXPECT_EQ(second.ForMedium(0).Gain(1.5, 0)->values(), first.ForMedium(0).Gain(1.5, 0)->values());
    EXPECT_EQ(second.tables_loaded(), 1);
    EXPECT_EQ(log.Text().find("bad gain"), std::string::npos) << log.Text();
  }
}

}  // namespace
}  // namespace haze
