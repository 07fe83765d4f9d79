// End-to-end tests of `haze run`, `haze compare` and `haze validate` on
// manifests: results layout, resume after a simulated kill (bitwise the same
// images), reference cache hits and misses, dry runs, regressions.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/film/image_io.h"
#include "tests/common/run_haze.h"
#include "tests/common/temp_dir.h"

namespace fs = std::filesystem;
using json = nlohmann::json;
using haze::test::RunHaze;

namespace {

class ExperimentTest : public ::testing::Test {
 protected:
  // Pass budgets only: the images are deterministic, so reruns compare bitwise.
  json Tiny() const {
    return {{"name", "tiny"},
            {"scenes",
             {{{"id", "sphere"},
               {"file", std::string(HAZE_SOURCE_DIR) + "/configs/scenes/translucent_sphere.json"},
               {"overrides", {{"/camera/resolution", {12, 10}}}}}}},
            {"methods",
             {{{"id", "vp"}, {"integrator", "volpath"}}, {{"id", "lt"}, {"integrator", "lighttrace"}}}},
            {"budget", {{"passes", 6}}},
            {"seeds", 2},
            {"reference", {{"integrator", "volpath"}, {"budget", {{"passes", 24}}}}},
            {"metrics", {{"mask", "medium"}}}};
  }
  std::string Write(const json& manifest, const std::string& name = "m.json") const {
    const std::string path = (dir_.path() / name).string();
    std::ofstream(path) << manifest.dump(2);
    return path;
  }
  std::string Env() const { return "HAZE_REFERENCE_DIR=" + (dir_.path() / "refs").string(); }
  std::string Out(const std::string& name) const { return (dir_.path() / name).string(); }
  static json Read(const std::string& path) {
    json j;
    std::ifstream(path) >> j;
    return j;
  }
  static std::vector<float> Pixels(const std::string& exr) { return haze::ReadExr(exr).layers[0].rgb; }

  haze::test::TempDir dir_;
};

TEST_F(ExperimentTest, RunWritesResultsAndResumeRedoesOnlyUnfinishedJobs) {
  const std::string manifest = Write(Tiny());
  const auto first = RunHaze("run " + manifest + " -q -o " + Out("r"), Env());
  ASSERT_EQ(first.exit_code, 0) << first.output;
  EXPECT_NE(first.output.find("4 jobs: 4 rendered"), std::string::npos) << first.output;

  const json r = Read(Out("r/results.json"));
  ASSERT_EQ(r["jobs"].size(), 4u);
  EXPECT_EQ(r["jobs"][0]["id"], "sphere.vp.s1");
  EXPECT_EQ(r["jobs"][3]["id"], "sphere.lt.s2");
  for (const json& j : r["jobs"]) {
    EXPECT_EQ(j["status"], "done");
    EXPECT_EQ(j["passes"], 6);
    EXPECT_TRUE(fs::exists(Out("r/" + j["image"].get<std::string>())));
    ASSERT_FALSE(j["checkpoints"].empty());  // geometric in passes: 1, 2, 4
    EXPECT_EQ(j["checkpoints"].size(), 3u);
    for (const char* layer : {"color", "order.0", "order.1", "order.2", "order.3plus"})
      EXPECT_TRUE(j["final"]["metrics"].contains(layer)) << layer;
    EXPECT_GT(j["final"]["metrics"]["color"]["rel_mse"].get<double>(), 0);
    EXPECT_LT(j["final"]["metrics"]["color"]["pixels"].get<int>(), 120);  // the medium mask
  }
  ASSERT_EQ(r["groups"].size(), 2u);
  EXPECT_TRUE(r["groups"][0]["metrics"]["color"].contains("bias2"));
  ASSERT_EQ(r["references"].size(), 1u);
  EXPECT_FALSE(r["references"][0]["from_cache"].get<bool>());
  EXPECT_TRUE(fs::exists(Out("r/report.html")));
  EXPECT_TRUE(fs::exists(Out("r/manifest.json")));
  EXPECT_FALSE(fs::exists(Out("r/jobs/sphere.vp.s1/checkpoint.1.exr")));  // snapshots are opt-in

  // The same directory again without --resume is refused and changes nothing.
  const auto refused = RunHaze("run " + manifest + " -q -o " + Out("r"), Env());
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_NE(refused.output.find("--resume"), std::string::npos) << refused.output;

  // Simulate a kill inside job 3: its sidecar never got written, its EXR is half there.
  const std::string victim = Out("r/jobs/sphere.lt.s1");
  const std::vector<float> before = Pixels(victim + "/image.exr");
  const std::vector<float> kept = Pixels(Out("r/jobs/sphere.vp.s2/image.exr"));
  fs::remove(victim + "/image.json");
  fs::resize_file(victim + "/image.exr", fs::file_size(victim + "/image.exr") / 2);
  const auto resumed = RunHaze("run " + manifest + " -q --resume -o " + Out("r"), Env());
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("1 rendered, 3 kept from before"), std::string::npos) << resumed.output;
  EXPECT_EQ(Pixels(victim + "/image.exr"), before);  // same passes, same seed: bitwise the same
  EXPECT_EQ(Pixels(Out("r/jobs/sphere.vp.s2/image.exr")), kept);
  const json again = Read(Out("r/results.json"));
  EXPECT_TRUE(again["references"][0]["from_cache"].get<bool>());
  EXPECT_EQ(again["jobs"][2]["final"]["metrics"], r["jobs"][2]["final"]["metrics"]);

  // A changed job definition is not "finished": a new budget reruns every job.
  json bigger = Tiny();
  bigger["budget"]["passes"] = 7;
  const auto changed = RunHaze("run " + Write(bigger) + " -q --resume -o " + Out("r"), Env());
  ASSERT_EQ(changed.exit_code, 0) << changed.output;
  EXPECT_NE(changed.output.find("4 rendered, 0 kept"), std::string::npos) << changed.output;
}

// Fault injection: SIGKILL at 20 moments spread over a run (in the
// reference render, a job, a results or report write). Each time, --resume
// must keep every job that had finished (byte for byte), redo the rest, and
// leave no truncated file that counts as a result.
TEST_F(ExperimentTest, SigkillAtTwentyMomentsThenResumeLosesNothing) {
  json m = Tiny();
  m["budget"] = {{"seconds", 0.12}};
  m["checkpoints"] = {{"seconds", {0.03, 0.06}}};
  const std::string manifest = Write(m);
  auto slurp = [](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  std::vector<int> kept_counts;
  for (int trial = 0; trial < 20; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const std::string out = Out("k" + std::to_string(trial));
    // Fresh reference cache every 4th trial, so early kills also land in reference renders.
    const std::string env =
        "HAZE_REFERENCE_DIR=" + (dir_.path() / ("refs" + std::to_string(trial / 4))).string();
    const double delay = 0.05 + 0.045 * trial;  // 0.05 .. 0.9 s
    RunHaze("run " + manifest + " -q -o " + out, "timeout -s KILL " + std::to_string(delay) + " env " + env);

    std::map<std::string, std::string> finished;  // job -> its EXR bytes
    if (fs::exists(out + "/jobs"))
      for (const auto& e : fs::directory_iterator(out + "/jobs")) {
        const std::string text = slurp(e.path() / "image.json");
        const json sidecar = json::accept(text) ? json::parse(text) : json();
        if (sidecar.is_object() && sidecar.value("complete", false))
          finished[e.path().filename().string()] = slurp(e.path() / "image.exr");
      }
    const auto resumed = RunHaze("run " + manifest + " -q --resume -o " + out, env);
    ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
    kept_counts.push_back(int(finished.size()));
    EXPECT_NE(resumed.output.find(std::to_string(finished.size()) + " kept from before"), std::string::npos)
        << resumed.output;
    for (const auto& [id, bytes] : finished)
      EXPECT_EQ(slurp(out + "/jobs/" + id + "/image.exr"), bytes) << id;
    const json r = Read(out + "/results.json");
    ASSERT_EQ(r["jobs"].size(), 4u);
    for (const json& j : r["jobs"]) {
      EXPECT_EQ(j["status"], "done") << j["id"];
      EXPECT_NO_THROW(haze::ReadExr(out + "/" + j["image"].get<std::string>())) << j["id"];
    }
    for (const auto& e : fs::recursive_directory_iterator(out))
      EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
    fs::remove_all(out);
  }
  // Not vacuous: some kills came before any job finished, some after several.
  EXPECT_EQ(*std::min_element(kept_counts.begin(), kept_counts.end()), 0);
  EXPECT_GE(*std::max_element(kept_counts.begin(), kept_counts.end()), 1);
}

TEST_F(ExperimentTest, TableMethodsBuildTablesOnceAndMeasureOrdersAboveM) {
  json m = Tiny();
  m["methods"] = {
      {{"id", "ms"}, {"integrator", "vrl_ms"}, {"params", {{"table_photons", 2048}, {"vrl_paths", 8}}}}};
  m["budget"] = {{"passes", 2}};
  const std::string env = Env() + " HAZE_CACHE_DIR=" + (dir_.path() / "tables").string();
  const auto r = RunHaze("run " + Write(m) + " -q -o " + Out("t"), env);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json res = Read(Out("t/results.json"));
  // One row per table per job: the first seed builds, the second loads
  // what the first built (same file, same size).
  ASSERT_EQ(res["tables"].size() % 2, 0u) << res["tables"].dump();
  ASSERT_GT(res["tables"].size(), 0u);
  const size_t per_job = res["tables"].size() / 2;
  for (size_t i = 0; i < res["tables"].size(); ++i) {
    const json& t = res["tables"][i];
    const bool first = i < per_job;
    EXPECT_EQ(t["job"], res["jobs"][first ? 0 : 1]["id"]);
    EXPECT_EQ(t["from_cache"].get<bool>(), !first) << t.dump();
    EXPECT_EQ(t["source"], "segment");  // vrl_ms reads segment tables only
    EXPECT_EQ(t["photons"], 2048);
    EXPECT_GT(t["bytes"].get<int64_t>(), 0);
    EXPECT_GT(t["statistical_error"].get<double>(), 0);
    EXPECT_LE(t["codec_error"].get<double>(), 0.01);  // the default tolerance
    EXPECT_TRUE(fs::exists(t["file"].get<std::string>())) << t.dump();
    if (!first) {
      EXPECT_EQ(t["file"], res["tables"][i - per_job]["file"]);
    }
  }
  EXPECT_GT(res["jobs"][0]["tables"]["built"].get<int>(), 0);
  EXPECT_EQ(res["jobs"][1]["tables"]["built"], 0);
  for (const json& j : res["jobs"]) {
    EXPECT_GT(j["table_seconds"].get<double>(), 0);
    const json& metrics = j["final"]["metrics"];
    EXPECT_TRUE(metrics.contains("orders>=3")) << metrics.dump();
    EXPECT_FALSE(metrics.contains("ms")) << "the reference has no ms layer: it is measured within orders>=3";
  }
}

TEST_F(ExperimentTest, ChargedTablesComeOutOfTheTimeBudget) {
  json m = Tiny();
  m["methods"] = {
      {{"id", "ms"}, {"integrator", "vrl_ms"}, {"params", {{"table_photons", 2048}, {"vrl_paths", 8}}}}};
  m["budget"] = {{"seconds", 0.5}, {"charge_tables", true}};
  m["seeds"] = 1;
  const std::string env = Env() + " HAZE_CACHE_DIR=" + (dir_.path() / "tables").string();
  const auto r = RunHaze("run " + Write(m) + " -q -o " + Out("c"), env);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json job = Read(Out("c/results.json"))["jobs"][0];
  EXPECT_GE(job["passes"].get<int>(), 1);  // even when the tables took the whole budget
  EXPECT_DOUBLE_EQ(job["render_budget_seconds"].get<double>(),
                   std::max(1e-9, 0.5 - job["table_seconds"].get<double>()));
  json passes = Tiny();
  passes["budget"]["charge_tables"] = true;  // meaningless with a pass budget: refused
  const auto bad = RunHaze("validate " + Write(passes, "p.json"));
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("/budget: \"charge_tables\" needs a time budget"), std::string::npos)
      << bad.output;
}

TEST_F(ExperimentTest, SnapshotsKeepEachCheckpointsImage) {
  json m = Tiny();
  m["checkpoints"] = {{"passes", {2, 5}}, {"snapshots", true}};
  ASSERT_EQ(RunHaze("run " + Write(m) + " -q --only 'sphere.vp.s1' -o " + Out("s"), Env()).exit_code, 0);
  const std::string job = Out("s/jobs/sphere.vp.s1/");
  EXPECT_TRUE(fs::exists(job + "checkpoint.2.exr"));
  EXPECT_TRUE(fs::exists(job + "checkpoint.5.exr"));
  EXPECT_FALSE(fs::exists(job + "checkpoint.6.exr"));
  const json r = Read(Out("s/results.json"));
  EXPECT_EQ(r["jobs"][0]["checkpoints"][1]["passes"], 5);
  EXPECT_EQ(haze::ReadExr(job + "checkpoint.5.exr").layers.size(),
            haze::ReadExr(job + "image.exr").layers.size());
}

TEST_F(ExperimentTest, ReferenceCacheHitsAndMisses) {
  ASSERT_EQ(RunHaze("run " + Write(Tiny()) + " -q --only 'sphere.vp.s1' -o " + Out("a"), Env()).exit_code, 0);
  ASSERT_EQ(RunHaze("run " + Write(Tiny()) + " -q --only 'sphere.vp.s1' -o " + Out("b"), Env()).exit_code, 0);
  const json a = Read(Out("a/results.json")), b = Read(Out("b/results.json"));
  EXPECT_FALSE(a["references"][0]["from_cache"].get<bool>());
  EXPECT_TRUE(b["references"][0]["from_cache"].get<bool>());
  EXPECT_EQ(a["references"][0]["key"], b["references"][0]["key"]);
  EXPECT_EQ(a["jobs"].size(), 1u);

  // Another reference budget or scene content is another key (a miss).
  json other_budget = Tiny(), other_scene = Tiny();
  other_budget["reference"]["budget"]["passes"] = 25;
  other_scene["scenes"][0]["overrides"]["/media/milky/g"] = 0.2;
  for (const json* m : {&other_budget, &other_scene}) {
    const std::string out = Out(m == &other_budget ? "c" : "d");
    ASSERT_EQ(RunHaze("run " + Write(*m) + " -q --only 'sphere.vp.s1' -o " + out, Env()).exit_code, 0);
    const json c = Read(out + "/results.json");
    EXPECT_FALSE(c["references"][0]["from_cache"].get<bool>());
    EXPECT_NE(c["references"][0]["key"], a["references"][0]["key"]);
  }
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_.path() / "refs"), fs::directory_iterator()),
            9);  // 3 x exr/json/png
}

TEST_F(ExperimentTest, DryRunListsJobsAndBudgetAndRendersNothing) {
  json m = Tiny();
  m["sweeps"] = {{{"axes", {{"scene:/media/milky/albedo", {0.9, 0.99}}}}}};
  const auto r = RunHaze("run " + Write(m) + " --dry-run -o " + Out("x"), Env());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("8 jobs"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("sphere.lt.albedo=0.99.s2"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("to render, 24 passes"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("total budget: 96 passes"), std::string::npos) << r.output;  // 8 x 6 + 2 x 24
  EXPECT_FALSE(fs::exists(Out("x")));
  EXPECT_FALSE(fs::exists(dir_.path() / "refs"));
}

TEST_F(ExperimentTest, ValidateAcceptsManifestsAndBadOnesExitWithTwo) {
  const auto ok = RunHaze("validate " + Write(Tiny()));
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_NE(ok.output.find("manifest: 1 scenes, 2 methods, 4 jobs"), std::string::npos) << ok.output;
  json bad = Tiny();
  bad["methods"][1]["params"] = {{"rr_depth", "deep"}};
  const std::string path = Write(bad, "bad.json");
  for (const std::string& cmd : {"validate " + path, "run " + path + " -o " + Out("never")}) {
    const auto r = RunHaze(cmd, Env());
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(path + ": /methods/1/params"), std::string::npos) << r.output;
  }
  EXPECT_FALSE(fs::exists(Out("never")));
}

TEST_F(ExperimentTest, CompareFlagsRegressions) {
  json m = Tiny();
  m["methods"] = {{{"id", "vp"}, {"integrator", "volpath"}}};
  m["seeds"] = 1;
  ASSERT_EQ(RunHaze("run " + Write(m) + " -q -o " + Out("old"), Env()).exit_code, 0);
  fs::copy(Out("old"), Out("new"), fs::copy_options::recursive);
  const auto same = RunHaze("compare " + Out("old") + " " + Out("new"));
  EXPECT_EQ(same.exit_code, 0) << same.output;
  EXPECT_NE(same.output.find("1 compared, 0 regressed"), std::string::npos) << same.output;

  json r = Read(Out("new/results.json"));
  double& e = r["jobs"][0]["final"]["metrics"]["color"]["rel_mse"].get_ref<double&>();
  e *= 1.2;  // within the default 25 %
  std::ofstream(Out("new/results.json")) << r.dump();
  EXPECT_EQ(RunHaze("compare " + Out("old") + " " + Out("new")).exit_code, 0);
  const auto strict = RunHaze("compare " + Out("old") + " " + Out("new") + " --tolerance 0.1");
  EXPECT_EQ(strict.exit_code, 1) << strict.output;
  EXPECT_NE(strict.output.find("REGRESSED sphere.vp.s1"), std::string::npos) << strict.output;
  r["jobs"][0]["status"] = "failed";
  std::ofstream(Out("new/results.json")) << r.dump();
  EXPECT_EQ(RunHaze("compare " + Out("old") + " " + Out("new")).exit_code, 1);
}

}  // namespace
