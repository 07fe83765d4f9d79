// The bad-input corpus (tests/data/bad/): every scene and table file there is
// refused by the command line with a non-zero exit, a message naming the file
// and the JSON pointer, and no output; plus the command-line faults that need
// no file (absurd budgets, an output directory that cannot exist). Manifests
// of the corpus are checked in tests/unit/manifest_test.cpp.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/common/run_haze.h"
#include "tests/common/temp_dir.h"

namespace fs = std::filesystem;
using json = nlohmann::json;
using haze::test::RunHaze;

namespace {

const fs::path kBad = fs::path(HAZE_SOURCE_DIR) / "tests/data/bad";

json Expected(const std::string& folder) {
  json j;
  std::ifstream(kBad / folder / "expected.json") >> j;
  return j;
}

bool IsEmptyDir(const fs::path& dir) { return fs::is_empty(dir); }

TEST(BadInputCorpus, ScenesAreRefusedByRenderAndValidateWithFileAndPointer) {
  const json expected = Expected("scenes");
  haze::test::TempDir out;
  int checked = 0;
  for (const auto& entry : fs::directory_iterator(kBad / "scenes")) {
    const std::string name = entry.path().stem().string(), file = entry.path().string();
    if (name == "expected") continue;
    SCOPED_TRACE(name);
    ASSERT_TRUE(expected.contains(name)) << "add " << name << " to scenes/expected.json";
    const bool ok = name.size() > 3 && name.substr(name.size() - 3) == "_ok";
    const auto validate = RunHaze("validate " + file);
    const auto render = RunHaze("render " + file + " --spp 1 -q -o " + (out.path() / "x.exr").string());
    if (ok) {
      EXPECT_EQ(validate.exit_code, 0) << validate.output;
      EXPECT_EQ(render.exit_code, 0) << render.output;
      fs::remove_all(out.path());
      fs::create_directories(out.path());
    } else {
      const std::string where = file + ": " + expected[name]["pointer"].get<std::string>() + ": ";
      for (const auto* r : {&validate, &render}) {
        EXPECT_EQ(r->exit_code, 2) << r->output;
        EXPECT_NE(r->output.find(where), std::string::npos) << "wanted \"" << where << "\" in " << r->output;
        EXPECT_NE(r->output.find(expected[name]["message"].get<std::string>()), std::string::npos)
            << r->output;
      }
      EXPECT_TRUE(IsEmptyDir(out.path())) << "a refused scene wrote output";
    }
    ++checked;
  }
  EXPECT_EQ(checked + 1, int(expected.size()));
}

TEST(BadInputCorpus, DamagedTableFilesAreRefusedNamingTheFile) {
  const json expected = Expected("tables");
  int checked = 0;
  for (const auto& entry : fs::directory_iterator(kBad / "tables")) {
    if (entry.path().extension() != ".hzt") continue;
    const std::string name = entry.path().stem().string();
    SCOPED_TRACE(name);
    ASSERT_TRUE(expected.contains(name)) << "add " << name << " to tables/expected.json";
    const auto r = RunHaze("tables info " + entry.path().string());
    EXPECT_EQ(r.exit_code, 1) << r.output;
    EXPECT_NE(r.output.find(entry.path().string() + ": "), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(expected[name]["message"].get<std::string>()), std::string::npos) << r.output;
    ++checked;
  }
  EXPECT_EQ(checked + 1, int(expected.size()));
}

TEST(BadInputCorpus, AbsurdBudgetsAndImpossibleOutputPathsWriteNothing) {
  haze::test::TempDir out;
  const std::string scene = std::string(HAZE_SOURCE_DIR) + "/configs/scenes/translucent_sphere.json";
  for (const std::string budget : {"--spp 0", "--spp 10000000000", "--time 0", "--time 1e9", "--spp -3"}) {
    const auto r = RunHaze("render " + scene + " " + budget + " -o " + (out.path() / "x.exr").string());
    EXPECT_NE(r.exit_code, 0) << budget << ": " << r.output;
    EXPECT_NE(r.output.find(budget.substr(0, budget.find(' '))), std::string::npos) << r.output;
  }
  // An output directory under a regular file cannot be created: a clear error naming it.
  std::ofstream(out.path() / "file") << "not a directory";
  const std::string impossible = (out.path() / "file" / "sub" / "x.exr").string();
  const auto r = RunHaze("render " + scene + " --spp 1 -q -o " + impossible);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find((out.path() / "file").string()), std::string::npos) << r.output;
  EXPECT_EQ(std::distance(fs::directory_iterator(out.path()), fs::directory_iterator()), 1);  // only "file"
}

}  // namespace
