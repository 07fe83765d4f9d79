// End-to-end tests on a genuinely full disk: a small tmpfs mounted in a private mount namespace
// (`unshare -rm`, no root needed where user namespaces are allowed). Every writer must fail with a
// message naming the file and the reason (ENOSPC: "No space left on device"), leave no temporary or
// partial file, and keep the earlier results: the old file, or a run's finished jobs, which --resume
// completes once space is freed. Where the kernel refuses the namespace or the mount the tests skip,
// unless HAZE_REQUIRE_DISKFULL=1 (scripts/test.sh), where they fail.
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/film/image_io.h"
#include "mstables/table_file.h"
#include "tests/common/run_haze.h"
#include "tests/common/temp_dir.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

using haze::test::CommandResult;
using haze::test::RunCommand;
using haze::test::RunHaze;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Every regular file under `dir` (relative path -> bytes).
std::map<std::string, std::string> Files(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out[fs::relative(e.path(), dir).string()] = Slurp(e.path());
  return out;
}

std::vector<std::string> Temporaries(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp-") != std::string::npos) out.push_back(e.path().string());
  return out;
}

// What a tmpfs charges for the files under `dir`: whole pages.
uintmax_t PagesBytes(const fs::path& dir) {
  const uintmax_t page = uintmax_t(::sysconf(_SC_PAGESIZE));
  uintmax_t total = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) total += (e.file_size() + page - 1) / page * page;
  return total;
}

std::string RegexEscape(const std::string& text) {
  return std::regex_replace(text, std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)");
}

// The message names the file (quoted, as the writers do: `dir` then `file_pattern`, a regex) and says the
// disk is full.
testing::AssertionResult SaysDiskFull(const CommandResult& r, const std::string& dir,
                                      const std::string& file_pattern) {
  const std::regex full("'" + RegexEscape(dir) + "/" + file_pattern + "': .*No space left on device");
  if (std::regex_search(r.output, full)) return testing::AssertionSuccess();
  return testing::AssertionFailure() << "no \"'" << dir << "/" << file_pattern
                                     << "': ... No space left on device\" in:\n"
                                     << r.output;
}

std::string Haze(const std::string& args) { return std::string(HAZE_BINARY) + " " + args; }

class DiskFullTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // Not vacuous: the probe must see a write really fail with ENOSPC on the tmpfs.
    std::string why;
    for (const char* unshare : {"unshare -rm", "unshare -m"}) {
      fs::create_directories(dir_.path() / "probe_fs");
      const CommandResult r =
          RunCommand("LC_ALL=C " + std::string(unshare) + " sh -c 'mount -t tmpfs -o size=64k tmpfs " +
                     (dir_.path() / "probe_fs").string() + " && ! head -c 100000 /dev/zero > " +
                     (dir_.path() / "probe_fs/x").string() + "'");
      if (r.exit_code == 0 && r.output.find("No space left on device") != std::string::npos) {
        unshare_ = unshare;
        fs::remove_all(dir_.path() / "probe_fs");
        return;
      }
      why += std::string("\n  ") + unshare + ": " +
             (r.output.empty() ? "exit " + std::to_string(r.exit_code) : r.output);
    }
    const char* required = std::getenv("HAZE_REQUIRE_DISKFULL");
    if (required && std::string(required) == "1")
      FAIL() << "HAZE_REQUIRE_DISKFULL=1 but no full tmpfs can be made here (mount namespace refused):"
             << why;
    GTEST_SKIP() << "no full tmpfs can be made here (the kernel refuses the mount namespace or the mount):"
                 << why;
  }

  // Runs `steps` (shell command lines) one after another in one private mount namespace, on a tmpfs of
  // `bytes` mounted at Fs(); outputs go under Out() (Fs()/out). The tmpfs goes with the namespace, so a
  // copy of Out() as it was after step i is left in After(i). Returns each step's output and exit code.
  std::vector<CommandResult> OnTmpfs(uintmax_t bytes, const std::vector<std::string>& steps) {
    const std::string d = dir_.str();
    std::string script = "mount -t tmpfs -o size=" + std::to_string(bytes) + " tmpfs " + Fs() +
                         " || exit 97\n" + "mkdir " + Out() + "\n";
    for (size_t i = 0; i < steps.size(); ++i) {
      const std::string n = std::to_string(i);
      script +=
          "( " + steps[i] + " ) >" + d + "/step" + n + ".out 2>&1; echo $? >" + d + "/step" + n + ".rc\n";
      script += "mkdir " + After(i) + " && cp -R " + Out() + "/. " + After(i) + "/\n";
    }
    fs::create_directories(Fs());
    const fs::path script_path = dir_.Write("steps.sh", script);
    const CommandResult r = RunCommand(unshare_ + " sh " + script_path.string());
    EXPECT_EQ(r.exit_code, 0) << r.output;
    std::vector<CommandResult> out(steps.size());
    for (size_t i = 0; i < steps.size(); ++i) {
      const std::string n = std::to_string(i);
      out[i].output = Slurp(dir_.path() / ("step" + n + ".out"));
      const std::string rc = Slurp(dir_.path() / ("step" + n + ".rc"));
      out[i].exit_code = rc.empty() ? -1 : std::stoi(rc);
      RecordProperty("step" + n, out[i].output);  // the messages, in --gtest_output=xml
    }
    return out;
  }
  std::string Fs() const { return (dir_.path() / "fs").string(); }
  std::string Out() const { return Fs() + "/out"; }
  std::string After(size_t i) const { return (dir_.path() / ("after" + std::to_string(i))).string(); }

  // The quick-start sphere at `width` x `height`, written beside the tmpfs.
  std::string Scene(const std::string& name, int width, int height) const {
    json scene = json::parse(Slurp(std::string(HAZE_SOURCE_DIR) + "/configs/scenes/translucent_sphere.json"));
    scene["camera"]["resolution"] = {width, height};
    return dir_.Write(name + ".json", scene.dump()).string();
  }

  // Two jobs, a small one (8 x 8) first, then a big one (160 x 160); the references are as big.
  std::string TwoJobManifest() const {
    const std::string sphere = std::string(HAZE_SOURCE_DIR) + "/configs/scenes/translucent_sphere.json";
    const json manifest = {
        {"name", "diskfull"},
        {"scenes",
         {{{"id", "small"}, {"file", sphere}, {"overrides", {{"/camera/resolution", {8, 8}}}}},
          {{"id", "big"}, {"file", sphere}, {"overrides", {{"/camera/resolution", {160, 160}}}}}}},
        {"methods", {{{"id", "vp"}, {"integrator", "volpath"}}}},
        {"budget", {{"passes", 1}}},
        {"reference", {{"integrator", "volpath"}, {"budget", {{"passes", 2}}}}}};
    return dir_.Write("m.json", manifest.dump(2)).string();
  }

  haze::test::TempDir dir_;
  std::string unshare_;
};

// The EXR does not fit: nothing is left of the new image, the earlier one is untouched.
TEST_F(DiskFullTest, RenderFailsNamingTheExrAndKeepsTheEarlierImage) {
  const std::string small = Scene("small", 8, 8), big = Scene("big", 256, 256);
  const auto r = OnTmpfs(256 << 10, {Haze("render " + small + " --spp 1 -q -o " + Out() + "/out.exr"),
                                     Haze("render " + big + " --spp 1 -q -o " + Out() + "/out.exr")});
  ASSERT_EQ(r[0].exit_code, 0) << r[0].output;
  EXPECT_NE(r[1].exit_code, 0) << r[1].output;
  EXPECT_TRUE(SaysDiskFull(r[1], Out(), "out\\.exr"));
  const auto before = Files(After(0)), after = Files(After(1));
  EXPECT_EQ(before.size(), 3u);  // out.exr, out.json, out.png
  EXPECT_TRUE(after == before) << "the earlier image, sidecar and preview, byte for byte; nothing else";
  EXPECT_EQ(haze::ReadExr(After(1) + "/out.exr").layers[0].width, 8);
}

// The EXR fits but its preview does not: the new EXR is whole, but no sidecar (and no preview) of the
// earlier image is left to vouch for it.
TEST_F(DiskFullTest, RenderFailingAtThePreviewLeavesNoStaleSidecar) {
  const std::string small = Scene("small", 8, 8), big = Scene("big", 256, 256);
  const auto probe = RunHaze("render " + big + " --spp 1 -q -o " + dir_.str() + "/probe/out.exr");
  ASSERT_EQ(probe.exit_code, 0) << probe.output;
  // Leave room for the EXR (the timings in its header vary by a few bytes), then hardly any.
  const uintmax_t keep = fs::file_size(dir_.path() / "probe/out.exr") + 64;
  const std::string fill = "bs=$(stat -f -c %S " + Fs() + "); head -c $(( ($(stat -f -c %a " + Fs() +
                           ") - (" + std::to_string(keep) + " + bs - 1) / bs) * bs )) /dev/zero > " + Fs() +
                           "/filler && ";
  const auto r = OnTmpfs(4 << 20, {Haze("render " + small + " --spp 1 -q -o " + Out() + "/out.exr"),
                                   fill + Haze("render " + big + " --spp 1 -q -o " + Out() + "/out.exr")});
  ASSERT_EQ(r[0].exit_code, 0) << r[0].output;
  EXPECT_NE(r[1].exit_code, 0) << r[1].output;
  EXPECT_TRUE(SaysDiskFull(r[1], Out(), "out\\.png"));
  const auto after = Files(After(1));
  EXPECT_EQ(after.size(), 1u) << "only out.exr; no out.json, out.png or temporary";
  ASSERT_TRUE(after.count("out.exr"));
  EXPECT_EQ(haze::ReadExr(After(1) + "/out.exr").layers[0].width, 256);
}

// A run whose second job does not fit: the first stays done, results.json stays readable, nothing of the
// failed job is left; once the filler is removed, --resume renders only the failed job.
TEST_F(DiskFullTest, RunKeepsFinishedJobsAndResumesOnceSpaceIsFreed) {
  const std::string m = TwoJobManifest();
  const std::string env = "HAZE_REFERENCE_DIR=" + dir_.str() + "/refs ";

  // The whole run on a roomy disk sizes the tmpfs: everything but 3/4 of the big job fits.
  const auto probe = RunHaze("run " + m + " -q -o " + dir_.str() + "/probe", env);
  ASSERT_EQ(probe.exit_code, 0) << probe.output;
  const uintmax_t total = PagesBytes(dir_.path() / "probe");
  const uintmax_t big = PagesBytes(dir_.path() / "probe/jobs/big.vp.s1");
  const uintmax_t room = total - big + big / 4, filler = 8 << 20;
  ASSERT_GT(big, total / 4) << "the big job must dominate the run for the sizes below to hold";

  const std::string run = env + Haze("run " + m + " -q -o " + Out() + "/r");
  const auto r = OnTmpfs(room + filler,
                         {"head -c " + std::to_string(filler) + " /dev/zero > " + Fs() + "/filler && " + run,
                          "rm " + Fs() + "/filler && " + run + " --resume"});

  EXPECT_EQ(r[0].exit_code, 1) << r[0].output;  // a job failed
  EXPECT_TRUE(SaysDiskFull(r[0], Out(), "r/jobs/big\\.vp\\.s1/image\\.(exr|png|json)"));
  const fs::path failed = After(0) + "/r";
  EXPECT_TRUE(Temporaries(failed).empty()) << testing::PrintToString(Temporaries(failed));
  EXPECT_FALSE(fs::exists(failed / "jobs/big.vp.s1")) << "nothing of the failed job";
  const json results = json::parse(Slurp(failed / "results.json"));  // whole: the new version or the old
  ASSERT_EQ(results["jobs"].size(), 2u);
  EXPECT_EQ(results["jobs"][0]["id"], "small.vp.s1");
  EXPECT_EQ(results["jobs"][0]["status"], "done");
  EXPECT_NE(results["jobs"][1]["status"], "done");
  EXPECT_EQ(json::parse(Slurp(failed / "jobs/small.vp.s1/image.json"))["complete"], true);
  EXPECT_EQ(haze::ReadExr(failed / "jobs/small.vp.s1/image.exr").layers[0].width, 8);

  ASSERT_EQ(r[1].exit_code, 0) << r[1].output;
  EXPECT_NE(r[1].output.find("2 jobs: 1 rendered, 1 kept from before, 0 failed"), std::string::npos)
      << r[1].output;
  const fs::path resumed = After(1) + "/r";
  EXPECT_EQ(Slurp(resumed / "jobs/small.vp.s1/image.exr"), Slurp(failed / "jobs/small.vp.s1/image.exr"));
  const json done = json::parse(Slurp(resumed / "results.json"));
  for (const json& j : done["jobs"]) EXPECT_EQ(j["status"], "done") << j["id"];
  EXPECT_EQ(haze::ReadExr(resumed / "jobs/big.vp.s1/image.exr").layers[0].width, 160);
  EXPECT_TRUE(Temporaries(resumed).empty()) << testing::PrintToString(Temporaries(resumed));
}

// The references are copied into the results first; a copy that does not fit names the copy (not a
// temporary, and not as "Input/output error", as std::filesystem::copy_file would).
TEST_F(DiskFullTest, RunFailsNamingTheReferenceCopy) {
  const std::string run = Haze("run " + TwoJobManifest() + " -q -o " + Out() + "/r");
  const auto r = OnTmpfs(64 << 10, {"HAZE_REFERENCE_DIR=" + dir_.str() + "/refs " + run});
  EXPECT_EQ(r[0].exit_code, 1) << r[0].output;
  EXPECT_TRUE(SaysDiskFull(r[0], Out(), "r/references/[0-9a-f]+\\.exr"));
  EXPECT_TRUE(Temporaries(After(0)).empty()) << testing::PrintToString(Temporaries(After(0)));
  EXPECT_FALSE(fs::exists(After(0) + "/r/jobs/small.vp.s1")) << "no job ran";
}

// A table that does not fit: the earlier table at the same path is untouched.
TEST_F(DiskFullTest, TablesBuildFailsNamingTheTableAndKeepsTheEarlierOne) {
  const std::string build = "tables build --source point --albedo 0.9 --g 0.3 --photons 2048 --extent 5 -q ";
  const std::string out = " -o " + Out() + "/t.hzt";
  const auto r = OnTmpfs(16 << 10, {Haze(build + "--grid 8 16 4 2" + out),      // about 3 kB
                                    Haze(build + "--grid 24 48 12 6" + out)});  // about 37 kB
  ASSERT_EQ(r[0].exit_code, 0) << r[0].output;
  EXPECT_NE(r[1].exit_code, 0) << r[1].output;
  EXPECT_TRUE(SaysDiskFull(r[1], Out(), "t\\.hzt"));
  const auto before = Files(After(0)), after = Files(After(1));
  ASSERT_EQ(before.size(), 1u);
  EXPECT_TRUE(after == before) << "the earlier table, byte for byte; nothing else";
  EXPECT_EQ(haze::ReadTableFileInfo(After(1) + "/t.hzt").definition.grid.n_rho, 8);
}

}  // namespace
