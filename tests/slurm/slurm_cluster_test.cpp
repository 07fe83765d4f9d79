// `haze submit --slurm` on a real single-node Slurm cluster (slurm-wlm and
// munge from Debian, started on localhost by scripts/slurm_local.sh in a temp
// dir): the shard array and its afterok merge job reproduce the local run
// bitwise; with a shard task missing, the merge job refuses and writes
// nothing, and resubmitting that task alone completes the run.
//
// Needs root and the Slurm packages (scripts/setup.sh installs them). Where
// they are missing the test is skipped, unless HAZE_REQUIRE_SLURM=1 (set by
// scripts/test.sh, so CI runs it) makes that a failure. ctest label: slurm.
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/common/run_haze.h"
#include "tests/common/same_results.h"
#include "tests/common/temp_dir.h"

namespace fs = std::filesystem;
using json = nlohmann::json;
using haze::test::RunCommand;
using haze::test::RunHaze;

namespace {

std::string Script() { return std::string(HAZE_SOURCE_DIR) + "/scripts/slurm_local.sh"; }

class SlurmClusterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const bool required =
        std::getenv("HAZE_REQUIRE_SLURM") && std::string(std::getenv("HAZE_REQUIRE_SLURM")) == "1";
    const auto available = RunCommand(Script() + " available");
    std::string why;
    if (available.exit_code != 0) why = available.output;
    if (why.empty() && ::getuid() != 0) why = "starting slurmd needs root";
    if (!why.empty()) {
      if (required) FAIL() << "HAZE_REQUIRE_SLURM=1 but Slurm cannot run here: " << why;
      GTEST_SKIP() << "Slurm cannot run here: " << why;
    }
    cluster_ = dir_.path() / "cluster";
    const auto started = RunCommand(Script() + " start " + cluster_.string());
    ASSERT_EQ(started.exit_code, 0) << started.output;
    running_ = true;
  }
  void TearDown() override {
    if (running_) RunCommand(Script() + " stop " + cluster_.string());
  }

  std::string Env() const {
    return "SLURM_CONF=" + (cluster_ / "slurm.conf").string() +
           " HAZE_REFERENCE_DIR=" + (dir_.path() / "refs").string() +
           " HAZE_CACHE_DIR=" + (dir_.path() / "tables").string();
  }

  // Waits until Slurm job `id` has left the queue; returns its final state.
  std::string WaitFor(const std::string& id) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
    while (std::chrono::steady_clock::now() < deadline) {
      const auto q = RunCommand(Env() + " squeue -h -j " + id + " -o %T");
      if (q.exit_code == 0 && q.output.find_first_not_of(" \n") == std::string::npos) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
    }
    const auto show = RunCommand(Env() + " scontrol -o show job " + id);
    const auto at = show.output.find("JobState=");
    return at == std::string::npos ? "UNKNOWN (" + show.output + ")"
                                   : show.output.substr(at + 9, show.output.find(' ', at) - at - 9);
  }

  // "submitted shard array A (...) and merge job M (...)": M.
  static std::string MergeJobId(const std::string& output) {
    const auto at = output.find("merge job ");
    if (at == std::string::npos) return "";
    return output.substr(at + 10, output.find(' ', at + 10) - at - 10);
  }

  haze::test::TempDir dir_;
  fs::path cluster_;
  bool running_ = false;
};

TEST_F(SlurmClusterTest, ShardArrayAndMergeJobReproduceTheLocalRun) {
  json m = haze::test::ReadJson(fs::path(HAZE_SOURCE_DIR) / "configs/experiments/shard-check.json");
  m["scenes"][0]["file"] = std::string(HAZE_SOURCE_DIR) + "/configs/scenes/translucent_sphere.json";
  const fs::path manifest = dir_.path() / "m.json";
  std::ofstream(manifest) << m.dump(2);
  const std::string only = " --only 'sphere.v*'";  // volpath, vrl, vrl_ms
  const fs::path local = dir_.path() / "local", remote = dir_.path() / "remote";
  const auto run = RunHaze("run " + manifest.string() + " -q -o " + local.string() + only, Env());
  ASSERT_EQ(run.exit_code, 0) << run.output;

  const std::string submit = "submit " + manifest.string() +
                             " --slurm -n 4 --split passes --array-limit 2 -o " + remote.string() + only;
  // Shard 2 left out, as if its task had failed: the merge job must refuse.
  const auto partial = RunHaze(submit + " --tasks 0,1,3", Env());
  ASSERT_EQ(partial.exit_code, 0) << partial.output;
  const std::string refused = WaitFor(MergeJobId(partial.output));
  EXPECT_EQ(refused, "FAILED");
  std::ifstream merge_log(remote / "slurm/merge.out");
  const std::string log((std::istreambuf_iterator<char>(merge_log)), {});
  EXPECT_NE(log.find("missing shard 2 of 4"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(remote / "results.json"));

  // Resubmit the missing task alone; its merge job completes the run.
  const auto rest = RunHaze(submit + " --tasks 2", Env());
  ASSERT_EQ(rest.exit_code, 0) << rest.output;
  EXPECT_EQ(WaitFor(MergeJobId(rest.output)), "COMPLETED");
  ASSERT_TRUE(fs::exists(remote / "results.json"));
  haze::test::ExpectSameResults(local, remote);
  const json r = haze::test::ReadJson(remote / "results.json");
  EXPECT_EQ(r["sharding"]["count"], 4);
}

}  // namespace
