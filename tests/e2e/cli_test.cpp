// End-to-end tests of the haze command line: outputs, errors, interruption.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/film/image_io.h"
#include "tests/common/run_haze.h"

namespace fs = std::filesystem;

namespace {

using haze::test::CommandResult;
using haze::test::RunHaze;

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("haze_cli_" + std::to_string(getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string Scene(const std::string& name) const {
    return std::string(HAZE_SOURCE_DIR) + "/configs/scenes/" + name + ".json";
  }
  void WriteFile(const std::string& name, const std::string& text) const {
    std::ofstream(Path(name)) << text;
  }
  size_t FileCount() const {
    return size_t(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()));
  }

  fs::path dir_;
};

TEST_F(CliTest, RenderWritesExrSidecarAndPreview) {
  const auto r =
      RunHaze("render " + Scene("translucent_sphere") + " --spp 2 --seed 3 -q -o " + Path("out.exr"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_TRUE(fs::exists(Path("out.exr")));
  ASSERT_TRUE(fs::exists(Path("out.json")));
  ASSERT_TRUE(fs::exists(Path("out.png")));
  EXPECT_EQ(FileCount(), 3u) << "no temporary files left behind";

  const haze::ImageFile image = haze::ReadExr(Path("out.exr"));
  std::vector<std::string> names;
  for (const auto& l : image.layers) names.push_back(l.name);
  for (const char* expected : {"color", "order.0", "order.1", "order.2", "order.3plus", "variance"})
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  EXPECT_EQ(image.attributes.at("haze.integrator"), "volpath");
  EXPECT_EQ(image.attributes.at("haze.passes"), "2");
  EXPECT_EQ(image.attributes.at("haze.seed"), "3");

  nlohmann::json sidecar;
  std::ifstream(Path("out.json")) >> sidecar;
  EXPECT_EQ(sidecar["passes"], 2);
  EXPECT_EQ(sidecar["spp"], 2);
  EXPECT_EQ(sidecar["complete"], true);
  EXPECT_EQ(sidecar["interrupted"], false);
  EXPECT_EQ(sidecar["discarded_samples"], 0);
  for (const char* key : {"version", "scene_hash", "params", "params_hash", "wall_seconds", "cpu_seconds"})
    EXPECT_TRUE(sidecar.contains(key)) << key;
}

TEST_F(CliTest, OrderLayersOption) {
  const auto r =
      RunHaze("render " + Scene("translucent_sphere") + " --spp 1 -q --order-layers 5 -o " + Path("out.exr"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const haze::ImageFile image = haze::ReadExr(Path("out.exr"));
  bool found = false;
  for (const auto& l : image.layers) found |= l.name == "order.5plus";
  EXPECT_TRUE(found);
}

TEST_F(CliTest, BadSceneFailsBeforeAnyOutput) {
  WriteFile("bad.json", R"({"description": "bad", "camera": {"eye": [0,0,5], "target": [0,0,0], "fov": 40,
    "resolution": [8, 8]}, "materials": [{"name": "m", "type": "diffuse"}],
    "shapes": [{"type": "sphere", "center": [0,0,0], "radius": -1, "material": "m", "emission": 1}]})");
  const auto r = RunHaze("render " + Path("bad.json") + " --spp 1 -q -o " + Path("out.exr"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("/shapes/0/radius"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("bad.json"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(Path("out.exr")));
  EXPECT_FALSE(fs::exists(Path("out.json")));
}

TEST_F(CliTest, FailedJobKeepsEarlierResults) {
  ASSERT_EQ(RunHaze("render " + Scene("translucent_sphere") + " --spp 1 -q -o " + Path("out.exr")).exit_code,
            0);
  const auto before = fs::last_write_time(Path("out.exr"));
  const auto size = fs::file_size(Path("out.exr"));
  const auto r =
      RunHaze("render " + Scene("translucent_sphere") + " --spp 1 -q --set bogus=1 -o " + Path("out.exr"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("bogus"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("max_depth"), std::string::npos) << "lists the allowed parameters: " << r.output;
  EXPECT_EQ(fs::last_write_time(Path("out.exr")), before);
  EXPECT_EQ(fs::file_size(Path("out.exr")), size);
}

TEST_F(CliTest, ParameterRangeAndBudgetErrors) {
  auto r =
      RunHaze("render " + Scene("translucent_sphere") + " --spp 1 -q --set max_depth=-5 -o " + Path("o.exr"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("max_depth"), std::string::npos) << r.output;
  r = RunHaze("render " + Scene("translucent_sphere") + " -q -o " + Path("o.exr"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("--spp"), std::string::npos) << r.output;
  r = RunHaze("render " + Scene("translucent_sphere") + " --spp 1 -q -i nosuch -o " + Path("o.exr"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("volpath"), std::string::npos) << "names the known integrators: " << r.output;
  EXPECT_EQ(FileCount(), 0u);
}

TEST_F(CliTest, ListValidateDiff) {
  auto r = RunHaze("list");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("volpath"), std::string::npos);
  EXPECT_NE(r.output.find("max_order"), std::string::npos);

  r = RunHaze("validate " + Scene("cornell_box_medium"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("ok"), std::string::npos);
  WriteFile("broken.json", "{\"description\": \"x\",\n  \"camera\": }");
  r = RunHaze("validate " + Path("broken.json"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("line 2"), std::string::npos) << r.output;

  ASSERT_EQ(
      RunHaze("render " + Scene("translucent_sphere") + " --spp 2 -q --seed 1 -o " + Path("a.exr")).exit_code,
      0);
  ASSERT_EQ(
      RunHaze("render " + Scene("translucent_sphere") + " --spp 2 -q --seed 2 -o " + Path("b.exr")).exit_code,
      0);
  r = RunHaze("diff " + Path("a.exr") + " " + Path("b.exr"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("MSE"), std::string::npos);
  r = RunHaze("diff " + Path("a.exr") + " " + Path("a.exr") + " --layer order.1");
  EXPECT_NE(r.output.find("MSE 0 "), std::string::npos) << r.output;
}

TEST_F(CliTest, InterruptKeepsCompletePasses) {
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string scene = Scene("cornell_box_medium"), out = Path("out.exr");
    execl(HAZE_BINARY, HAZE_BINARY, "render", scene.c_str(), "--time", "60", "-q", "-o", out.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  kill(pid, SIGINT);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130);
  nlohmann::json sidecar;
  std::ifstream(Path("out.json")) >> sidecar;
  EXPECT_EQ(sidecar["interrupted"], true);
  EXPECT_EQ(sidecar["complete"], false);
  EXPECT_GE(sidecar["passes"].get<int>(), 1);
  const haze::ImageFile image = haze::ReadExr(Path("out.exr"));
  EXPECT_EQ(image.attributes.at("haze.passes"), sidecar["passes"].dump());
}

TEST_F(CliTest, CheckpointsDuringLongRender) {
  const auto r = RunHaze("render " + Scene("translucent_sphere") + " --time 1.5 --checkpoint 0.3 -q -o " +
                         Path("out.exr"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  nlohmann::json sidecar;
  std::ifstream(Path("out.json")) >> sidecar;
  EXPECT_EQ(sidecar["complete"], true);
  EXPECT_GT(sidecar["checkpoint_seconds"].get<double>(), 0.0);
  EXPECT_EQ(FileCount(), 3u);
}

}  // namespace
