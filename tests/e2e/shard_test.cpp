// Shards and merge (docs/sharding.md): `haze run --shard i/N` + `haze merge`
// reproduce the unsplit run of configs/experiments/shard-check.json bitwise
// for 1, 2, 3 and 7 shards on every integrator; missing, duplicate,
// unfinished and stale shards are refused by name; time budgets split as
// core-seconds and say so.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/film/image_io.h"
#include "tests/common/run_haze.h"
#include "tests/common/same_results.h"
#include "tests/common/temp_dir.h"

namespace fs = std::filesystem;
using json = nlohmann::json;
using haze::test::RunHaze;

namespace {

class ShardTest : public ::testing::Test {
 protected:
  static json Read(const fs::path& path) {
    json j;
    std::ifstream(path) >> j;
    return j;
  }
  // The shipped manifest with its scene path made absolute (it is rewritten into the temp dir).
  json ShardCheck() const {
    json m = Read(fs::path(HAZE_SOURCE_DIR) / "configs/experiments/shard-check.json");
    m["scenes"][0]["file"] = std::string(HAZE_SOURCE_DIR) + "/configs/scenes/translucent_sphere.json";
    return m;
  }
  std::string Write(const json& manifest, const std::string& name = "m.json") const {
    const fs::path path = dir_.path() / name;
    std::ofstream(path) << manifest.dump(2);
    return path.string();
  }
  std::string Env() const {
    return "HAZE_REFERENCE_DIR=" + (dir_.path() / "refs").string() +
           " HAZE_CACHE_DIR=" + (dir_.path() / "tables").string();
  }
  std::string Out(const std::string& name) const { return (dir_.path() / name).string(); }

  void RunWhole(const std::string& manifest, const std::string& out, const std::string& extra = "") {
    const auto r = RunHaze("run " + manifest + " -q -o " + Out(out) + extra, Env());
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  void RunShards(const std::string& manifest, const std::string& out, int n, const std::string& extra) {
    for (int i = 0; i < n; ++i) {
      const auto r = RunHaze("run " + manifest + " -q -o " + Out(out) + " --shard " + std::to_string(i) +
                                 "/" + std::to_string(n) + extra,
                             Env());
      ASSERT_EQ(r.exit_code, 0) << r.output;
    }
  }
  haze::test::CommandResult Merge(const std::string& args) { return RunHaze("merge -q " + args, Env()); }

  void ExpectSameResults(const std::string& a, const std::string& b) {
    haze::test::ExpectSameResults(Out(a), Out(b));
  }

  haze::test::TempDir dir_;
};

class ShardCountTest : public ShardTest, public ::testing::WithParamInterface<int> {};

TEST_P(ShardCountTest, MergedPassRangeShardsEqualTheUnsplitRunBitwise) {
  const int n = GetParam();
  const std::string manifest = Write(ShardCheck());
  RunWhole(manifest, "whole");
  RunShards(manifest, "split", n, " --split passes");
  const auto merged = Merge(Out("split"));
  ASSERT_EQ(merged.exit_code, 0) << merged.output;
  ExpectSameResults("whole", "split");
  // Every job really was cut into n contiguous pass ranges covering [0, 14).
  const json job = Read(Out("split/jobs/sphere.bdpt.s1/image.json"));
  ASSERT_EQ(job["shards"].size(), size_t(n));
  int64_t next = 0;
  for (const json& s : job["shards"]) {
    EXPECT_EQ(s["first_pass"], next);
    next += s["passes"].get<int64_t>();
  }
  EXPECT_EQ(next, 14);
}

INSTANTIATE_TEST_SUITE_P(Shards, ShardCountTest, ::testing::Values(1, 2, 3, 7));

TEST_F(ShardTest, BlockAccumulatedJobsMergeBitwiseToo) {
  // 200 passes: films sum in blocks of 2 (AccumulationBlock), shards start on
  // block boundaries, checkpoint 101 falls inside a block.
  json m = ShardCheck();
  m["methods"] = {{{"id", "volpath"}, {"integrator", "volpath"}},
                  {{"id", "lt"}, {"integrator", "lighttrace"}}};
  m["budget"] = {{"passes", 200}};
  m["checkpoints"] = {{"passes", {50, 101, 200}}};
  const std::string manifest = Write(m);
  RunWhole(manifest, "whole");
  RunShards(manifest, "split", 3, " --split passes");
  const auto merged = Merge(Out("split"));
  ASSERT_EQ(merged.exit_code, 0) << merged.output;
  ExpectSameResults("whole", "split");
  const json job = Read(Out("split/jobs/sphere.volpath.s1/image.json"));
  ASSERT_EQ(job["shards"].size(), 3u);
  EXPECT_EQ(job["shards"][1]["first_pass"], 66);  // blocks [33, 66) of 100: passes from 66
}

TEST_F(ShardTest, AutoSplitRunsWholeJobsAndSplitsTheRemainder) {
  // 5 jobs on 2 shards: 4 whole (round robin), the fifth split in two.
  const std::string manifest = Write(ShardCheck());
  const auto plan = RunHaze("run " + manifest + " --dry-run -o " + Out("auto") + " --shard 1/2", Env());
  EXPECT_NE(plan.output.find("3 pieces"), std::string::npos) << plan.output;
  RunWhole(manifest, "whole");
  RunShards(manifest, "auto", 2, "");
  const auto merged = Merge(Out("auto"));
  ASSERT_EQ(merged.exit_code, 0) << merged.output;
  ExpectSameResults("whole", "auto");
  const json r = Read(Out("auto/results.json"));
  EXPECT_EQ(r["sharding"]["split_jobs"], 1);
  EXPECT_EQ(r["jobs"][0]["dir"], "jobs/sphere.volpath.s1");
  std::ifstream report(Out("auto/report.html"));
  const std::string html((std::istreambuf_iterator<char>(report)), {});
  EXPECT_NE(html.find("data-sharding"), std::string::npos);
}

TEST_F(ShardTest, MergeRefusesMissingDuplicateUnfinishedAndStaleShardsAndIsIdempotent) {
  json m = ShardCheck();
  const std::string manifest = Write(m);
  const std::string only = " --only 'sphere.volpath*' --split passes";
  RunShards(manifest, "s", 3, only);
  const auto first = Merge(Out("s"));
  ASSERT_EQ(first.exit_code, 0) << first.output;
  const std::vector<float> pixels = haze::ReadExr(Out("s/jobs/sphere.volpath.s1/image.exr")).layers[0].rgb;
  const json metrics = Read(Out("s/results.json"))["jobs"][0]["final"]["metrics"];
  const auto again = Merge(Out("s"));  // idempotent
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_TRUE(haze::ReadExr(Out("s/jobs/sphere.volpath.s1/image.exr")).layers[0].rgb == pixels);
  EXPECT_EQ(Read(Out("s/results.json"))["jobs"][0]["final"]["metrics"], metrics);

  // The same shard given twice (a copy elsewhere).
  fs::create_directories(Out("copy/shards"));
  fs::copy(Out("s/shards/shard-0-of-3"), Out("copy/shards/shard-0-of-3"), fs::copy_options::recursive);
  const auto twice = Merge(Out("s") + " " + Out("copy") + " -o " + Out("m2"));
  EXPECT_NE(twice.exit_code, 0);
  EXPECT_NE(twice.output.find("shard 0 of 3 is there twice"), std::string::npos) << twice.output;

  // A missing shard, named.
  fs::rename(Out("s/shards/shard-1-of-3"), Out("held"));
  const auto missing = Merge(Out("s") + " -o " + Out("m3"));
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE(missing.output.find("missing shard 1 of 3"), std::string::npos) << missing.output;
  EXPECT_FALSE(fs::exists(Out("m3/results.json")));  // nothing written
  // ...found again when its folder is given as well.
  const auto found = Merge(Out("s") + " " + Out("held") + " -o " + Out("m4"));
  EXPECT_EQ(found.exit_code, 0) << found.output;
  EXPECT_TRUE(haze::ReadExr(Out("m4/jobs/sphere.volpath.s1/image.exr")).layers[0].rgb == pixels);

  // An unfinished shard.
  json record = Read(Out("held/shard.json"));
  record["complete"] = false;
  std::ofstream(Out("held/shard.json")) << record.dump();
  const auto unfinished = Merge(Out("s") + " " + Out("held") + " -o " + Out("m5"));
  EXPECT_NE(unfinished.exit_code, 0);
  EXPECT_NE(unfinished.output.find("unfinished shard 1 of 3"), std::string::npos) << unfinished.output;
  record["complete"] = true;
  std::ofstream(Out("held/shard.json")) << record.dump();

  // The manifest changed since the shards ran.
  m["budget"]["passes"] = 15;
  Write(m);
  const auto stale = Merge(Out("s") + " " + Out("held") + " -o " + Out("m6"));
  EXPECT_NE(stale.exit_code, 0);
  EXPECT_NE(stale.output.find("changed since the shards ran"), std::string::npos) << stale.output;
}

TEST_F(ShardTest, AShardResumesKeepingItsFinishedPieces) {
  const std::string manifest = Write(ShardCheck());
  const std::string args = "run " + manifest + " -q -o " + Out("r") + " --only 'sphere.vrl.*' --shard 0/2";
  ASSERT_EQ(RunHaze(args, Env()).exit_code, 0);
  const auto again = RunHaze(args, Env());
  EXPECT_NE(again.exit_code, 0);  // an earlier run is never overwritten silently
  EXPECT_NE(again.output.find("--resume"), std::string::npos) << again.output;
  const auto resumed = RunHaze(args + " --resume", Env());
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("0 rendered, 1 kept from before"), std::string::npos) << resumed.output;
}

TEST_F(ShardTest, TimeBudgetsSplitAsCoreSecondsAndTheReportSaysSo) {
  json m = ShardCheck();
  m["methods"] = {{{"id", "volpath"}, {"integrator", "volpath"}}};
  m["budget"] = {{"seconds", 0.3}};
  m["checkpoints"] = {{"seconds", {0.1}}};
  const std::string manifest = Write(m);
  RunShards(manifest, "t", 2, " --split passes --threads 1");
  const auto merged = Merge(Out("t"));
  ASSERT_EQ(merged.exit_code, 0) << merged.output;
  const json job = Read(Out("t/jobs/sphere.volpath.s1/image.json"));
  EXPECT_EQ(job["budget_accounting"]["mode"], "core-seconds");
  EXPECT_DOUBLE_EQ(job["budget_accounting"]["budget_core_seconds"].get<double>(),
                   0.3);  // 2 x 0.15 x 1 thread
  ASSERT_EQ(job["shards"].size(), 2u);
  EXPECT_EQ(job["shards"][1]["first_pass"], int64_t(1) << 32);  // disjoint random streams
  EXPECT_EQ(job["passes"],
            job["shards"][0]["passes"].get<int64_t>() + job["shards"][1]["passes"].get<int64_t>());
  EXPECT_DOUBLE_EQ(job["cpu_seconds"].get<double>(), job["shards"][0]["cpu_seconds"].get<double>() +
                                                         job["shards"][1]["cpu_seconds"].get<double>());
  const json r = Read(Out("t/results.json"));
  EXPECT_NE(r["sharding"]["summary"].get<std::string>().find("core-seconds"), std::string::npos);
  EXPECT_EQ(r["jobs"][0]["status"], "done");
}

TEST_F(ShardTest, BadShardArgumentsAreRefused) {
  const std::string manifest = Write(ShardCheck());
  for (const char* bad : {"3/3", "-1/2", "1", "a/b", "0/0"}) {
    const auto r = RunHaze("run " + manifest + " -q -o " + Out("b") + " --shard " + bad, Env());
    EXPECT_NE(r.exit_code, 0) << bad;
    EXPECT_NE(r.output.find("--shard expects i/N"), std::string::npos) << r.output;
  }
  const auto none = Merge(Out("nowhere-made"));
  EXPECT_NE(none.exit_code, 0);
  fs::create_directories(Out("empty"));
  const auto empty = Merge(Out("empty"));
  EXPECT_NE(empty.exit_code, 0);
  EXPECT_NE(empty.output.find("neither a shard folder"), std::string::npos) << empty.output;
}

}  // namespace
