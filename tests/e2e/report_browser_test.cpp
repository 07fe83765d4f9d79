// The experiment report (jobs/report.h) on a synthetic results directory: structure of the HTML, the
// embedded PNGs, and that headless Chromium renders it without errors.
#include <stb/stb_image.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/film/image_io.h"
#include "jobs/report.h"
#include "jobs/report_charts.h"
#include "tests/common/temp_dir.h"

namespace haze {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr int kSize = 16;
const std::vector<double> kThresholds = {0.1, 0.03, 0.01};

ImageLayer Reference(double albedo) {
  ImageLayer layer{"color", kSize, kSize, std::vector<float>(3 * kSize * kSize)};
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x)
      for (int c = 0; c < 3; ++c)
        layer.rgb[3 * (y * kSize + x) + c] =
            static_cast<float>(albedo * (0.1 + 0.05 * x + 0.02 * y + 0.1 * c));
  return layer;
}

// The reference scaled by (1 + bias) plus Gaussian noise of relative size sigma.
ImageLayer Noisy(const ImageLayer& ref, double bias, double sigma, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  ImageLayer out = ref;
  for (float& v : out.rgb) v = static_cast<float>(v * (1 + bias + sigma * normal(rng)));
  return out;
}

void WriteImage(const fs::path& path, const ImageLayer& color) {
  ImageFile file;
  file.layers = {color};
  ImageLayer order1 = color;
  order1.name = "order.1";
  file.layers.push_back(order1);
  fs::create_directories(path.parent_path());
  WriteExr(path, file);
}

json Metrics(double rel_mse) {
  json m = {
      {"mse", rel_mse * 0.1}, {"rel_mse", rel_mse}, {"nan_fraction", 0}, {"fireflies", 1}, {"pixels", 256}};
  if (!std::isfinite(rel_mse)) m["rel_mse"] = nullptr;
  return {{"color", m}, {"order.1", m}};
}

// A results directory following the schema: scene "slab" swept over albedo {0.9, 0.99}; methods
// "volpath" and "table" (numeric method sweep ms_order {1, 2}); seeds 1 and 2. One job failed, one
// finished job's image file is missing, one image has a NaN pixel and one checkpoint a null relMSE.
void MakeResults(const fs::path& dir) {
  json jobs = json::array(), groups = json::array(), refs = json::array();
  for (double albedo : {0.9, 0.99}) {
    const std::string a = albedo == 0.9 ? "0.9" : "0.99";
    const std::string key = "ref" + a;
    const ImageLayer ref = Reference(albedo);
    WriteImage(dir / ("references/" + key + ".exr"), ref);
    refs.push_back({{"key", key},
                    {"scene", "slab"},
                    {"sweep", {{"albedo", albedo}}},
                    {"image", "references/" + key + ".exr"},
                    {"integrator", "volpath"},
                    {"passes", 4096},
                    {"render_seconds", 30.0},
                    {"from_cache", true}});
    for (int variant = 0; variant < 3; ++variant) {
      const std::string method = variant == 0 ? "volpath" : "table";
      const int order = variant;  // ms_order 1 or 2 for the table method
      const double bias = variant == 0 ? 0.0 : 0.08 / order;
      json group_ids = json::array(), seeds = json::array();
      bool all_done = true;
      for (int seed = 1; seed <= 2; ++seed) {
        std::string id = "slab." + method + ".albedo=" + a;
        if (variant) id += ".ms_order=" + std::to_string(order);
        id += ".s" + std::to_string(seed);
        json job = {{"id", id},
                    {"scene", "slab"},
                    {"method", method},
                    {"integrator", method == "volpath" ? "volpath" : "vrl_table"},
                    {"seed", seed},
                    {"scene_sweep", {{"albedo", albedo}}},
                    {"method_sweep", variant ? json{{"ms_order", order}} : json::object()},
                    {"reference", key},
                    {"dir", "jobs/" + id},
                    {"image", "jobs/" + id + "/image.exr"},
                    {"status", "done"}};
        job["sweep"] = job["scene_sweep"];
        job["sweep"].update(job["method_sweep"]);
        group_ids.push_back(id);
        seeds.push_back(seed);
        if (albedo == 0.99 && variant == 2 && seed == 2) {
          job["status"] = "failed";
          job["error"] = "NaN explosion in <b>table</b> & \"friends\"";
          jobs.push_back(job);
          all_done = false;
          continue;
        }
        ImageLayer image = Noisy(ref, bias, 0.05 * (1 + variant), 100 * variant + seed + int(albedo * 100));
        if (variant == 1 && seed == 1) image.rgb[3 * 40 + 1] = NAN;
        if (!(albedo == 0.9 && variant == 2 && seed == 1))
          WriteImage(dir / job["image"].get<std::string>(), image);
        const double c = 0.05 * (1 + variant) * (seed == 1 ? 1.0 : 1.3), bias2 = bias * bias;
        json checkpoints = json::array();
        for (double t : {1.0, 2.0, 4.0, 8.0}) {
          const double e = (t == 2.0 && variant == 0 && seed == 2) ? NAN : c / t + bias2;
          checkpoints.push_back(
              {{"seconds", t + 0.01 * seed}, {"passes", int(100 * t)}, {"metrics", Metrics(e)}});
        }
        json tte = json::object();
        for (double thr : kThresholds) {
          std::ostringstream k;
          k << thr;
          tte[k.str()] = thr > bias2 && c / (thr - bias2) <= 8 ? json(c / (thr - bias2)) : json(nullptr);
        }
        job.update({{"passes", 800},
                    {"render_seconds", 8.0},
                    {"cpu_seconds", 15.9},
                    {"discarded_samples", variant == 1 ? 3 : 0},
                    {"checkpoints", checkpoints},
                    {"final",
                     {{"seconds", 8.0 + 0.01 * seed}, {"passes", 800}, {"metrics", Metrics(c / 8 + bias2)}}},
                    {"time_to_error", tte}});
        jobs.push_back(job);
      }
      json gm = {{"rel_mse", 0.1 / (1 + variant) + bias * bias},
                 {"bias2", bias * bias + 1e-4},
                 {"variance", 0.01},
                 {"seeds", seeds.size()}};
      groups.push_back({{"scene", "slab"},
                        {"method", method},
                        {"sweep", jobs.back()["sweep"]},
                        {"seeds", seeds},
                        {"jobs", group_ids}});
      if (all_done) groups.back()["metrics"] = {{"color", gm}, {"order.1", gm}};  // As the runner: all done.
    }
  }
  const json manifest = {{"name", "report <test>"}, {"methods", json::array({"volpath", "table"})}};
  const json results = {
      {"format", "haze-results-1"},
      {"name", "report <test>"},
      {"description", "synthetic & small"},
      {"haze_version", "0.0.test"},
      {"manifest_file", "/nowhere/manifest.json"},
      {"manifest", manifest},
      {"started_at", "2026-12-14T19:00:00Z"},
      {"updated_at", "2026-12-14T19:05:00Z"},
      {"machine", {{"hostname", "box"}, {"cores", 2}, {"cpu", "test cpu"}, {"os", "Debian"}}},
      {"budget", {{"seconds", 8}, {"passes", 0}}},
      {"metric_layers", {"color", "order.1"}},
      {"thresholds", kThresholds},
      {"mask", "all"},
      {"tables", json::array({{{"job", "sphere.vrl_ms.s1"},
                               {"source", "segment"},
                               {"albedo", 0.99},
                               {"g", 0},
                               {"min_order", 3},
                               {"extent", 24},
                               {"photons", 1048576},
                               {"seconds", 12.3},
                               {"bytes", 30000},
                               {"codec_error", 2e-8},
                               {"statistical_error", 0.035},
                               {"from_cache", false}}})},
      {"references", refs},
      {"jobs", jobs},
      {"groups", groups}};
  std::ofstream(dir / "results.json") << results.dump(2);
}

// Plain string scanning, no std::regex: libstdc++'s regex recurses once per
// character and overflows the stack (seen under ASan) on the report's long
// data: URIs and SVG blocks.
bool IsAttributeNameChar(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == ':' || c == '-';
}

// Every name="value" attribute in `text`, in order.
std::vector<std::pair<std::string, std::string>> Attributes(const std::string& text) {
  std::vector<std::pair<std::string, std::string>> out;
  for (size_t pos = text.find("=\""); pos != std::string::npos; pos = text.find("=\"", pos)) {
    size_t start = pos;
    while (start > 0 && IsAttributeNameChar(text[start - 1])) --start;
    const size_t end = text.find('"', pos + 2);
    if (end == std::string::npos) break;
    if (start < pos) out.emplace_back(text.substr(start, pos - start), text.substr(pos + 2, end - pos - 2));
    pos = end + 1;
  }
  return out;
}

// The [begin, end) ranges of `open` ... `close` (close included).
std::vector<std::string> Blocks(const std::string& text, const std::string& open, const std::string& close) {
  std::vector<std::string> out;
  for (size_t b = text.find(open); b != std::string::npos; b = text.find(open, b + 1)) {
    const size_t e = text.find(close, b);
    if (e == std::string::npos) break;
    out.push_back(text.substr(b, e + close.size() - b));
  }
  return out;
}

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

std::map<std::string, int> ChartCounts(const std::string& html) {
  std::map<std::string, int> counts;
  for (const std::string& tag : Blocks(html, "<svg class=\"chart\"", ">"))
    for (const auto& [name, value] : Attributes(tag))
      if (name == "data-chart") ++counts[value];
  return counts;
}

std::vector<uint8_t> DecodeBase64(const std::string& text) {
  std::vector<uint8_t> out;
  uint32_t buffer = 0;
  int bits = 0;
  for (char ch : text) {
    if (ch == '=') break;
    const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const char* pos = std::strchr(alphabet, ch);
    if (!pos || ch == 0) throw std::runtime_error(std::string("bad base64 character ") + ch);
    buffer = (buffer << 6) | static_cast<uint32_t>(pos - alphabet);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<uint8_t>((buffer >> bits) & 0xff));
    }
  }
  return out;
}

// Every SVG attribute value, lower-cased, that contains "nan" or "inf".
std::vector<std::string> NonFiniteAttributes(const std::string& html) {
  std::vector<std::string> bad;
  for (const std::string& block : Blocks(html, "<svg", "</svg>"))
    for (auto [name, value] : Attributes(block)) {
      for (char& ch : value) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      if (value.find("nan") != std::string::npos || value.find("inf") != std::string::npos)
        bad.push_back(name + "=\"" + value + "\"");
    }
  return bad;
}

const std::map<std::string, int> kExpectedCharts = {
    {"error-vs-time", 4}, {"speed-vs-accuracy", 2}, {"method-axis", 2}};  // 2 blocks; 2 metric layers

TEST(ReportTest, SyntheticResultsProduceCompleteSelfContainedHtml) {
  test::TempDir dir;
  MakeResults(dir.path());
  WriteReport(dir.path());
  const fs::path report = dir.path() / "report.html";
  ASSERT_TRUE(fs::exists(report));
  const std::string html = test::ReadFileBytes(report);
  if (const char* keep = std::getenv("HAZE_KEEP_REPORT"))
    fs::copy_file(report, keep, fs::copy_options::overwrite_existing);  // To look at it.

  EXPECT_EQ(ChartCounts(html), kExpectedCharts);
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  for (const auto& [name, target] : Attributes(html)) {
    if (name != "src" && name != "href") continue;
    EXPECT_TRUE(target.rfind("data:image/png;base64,", 0) == 0 || target.rfind("#", 0) == 0)
        << target.substr(0, 80);
  }

  // No NaN/Inf in any attribute of any SVG (coordinates above all).
  EXPECT_EQ(NonFiniteAttributes(html), std::vector<std::string>{});
  EXPECT_EQ(Count(html, "<svg"), 8u);

  // Every data: URI is a decodable PNG. Block 0.9: ref + 2 images (one file missing), 2 error maps, 3
  // crops; block 0.99: ref + 3 images, 3 maps, 4 crops; a colour scale each.
  int pngs = 0;
  for (size_t at = html.find("data:"); at != std::string::npos; at = html.find("data:", at + 5)) {
    // data:<type without ; , or ">;base64,<payload>, as the CSP's "img-src data:;" is not one.
    const size_t semi = html.find_first_of(";,\"", at + 5);
    if (semi == std::string::npos || html.compare(semi, 8, ";base64,") != 0) continue;
    EXPECT_EQ(html.substr(at + 5, semi - at - 5), "image/png");
    size_t end = semi + 8;
    while (end < html.size() && (std::isalnum(static_cast<unsigned char>(html[end])) || html[end] == '+' ||
                                 html[end] == '/' || html[end] == '='))
      ++end;
    const std::vector<uint8_t> bytes = DecodeBase64(html.substr(semi + 8, end - semi - 8));
    const uint8_t signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    ASSERT_GE(bytes.size(), 8u);
    EXPECT_TRUE(std::equal(signature, signature + 8, bytes.begin()));
    int w = 0, h = 0, n = 0;
    unsigned char* pixels =
        stbi_load_from_memory(bytes.data(), static_cast<int>(bytes.size()), &w, &h, &n, 3);
    EXPECT_NE(pixels, nullptr) << stbi_failure_reason();
    EXPECT_GT(w, 0);
    stbi_image_free(pixels);
    ++pngs;
  }
  EXPECT_EQ(pngs, 21);  // + one colour scale per block
  EXPECT_NE(html.find("missing jobs/slab.table.albedo=0.9.ms_order=2.s1/image.exr"), std::string::npos);

  // Header counts, stability matrix with the failed job's escaped error, tables and references.
  EXPECT_NE(html.find("data-count=\"done\">11 done"), std::string::npos);
  EXPECT_NE(html.find("data-count=\"failed\">1 failed"), std::string::npos);
  EXPECT_NE(html.find("report &lt;test&gt;"), std::string::npos);
  EXPECT_EQ(html.find("<b>table</b>"), std::string::npos);
  EXPECT_NE(
      html.find("title=\"slab.table.albedo=0.99.ms_order=2.s2: NaN explosion in &lt;b&gt;table&lt;/b&gt; "
                "&amp; &quot;friends&quot;\""),
      std::string::npos);
  EXPECT_NE(html.find("<table class=\"stability\">"), std::string::npos);
  EXPECT_NE(html.find("data-status=\"failed\""), std::string::npos);
  EXPECT_NE(html.find("data-status=\"warn\""), std::string::npos);  // discarded samples
  EXPECT_NE(html.find("<h2>Tables</h2>"), std::string::npos);
  EXPECT_NE(html.find("<td>sphere.vrl_ms.s1</td><td>segment</td><td>0.99</td>"), std::string::npos);
  EXPECT_NE(html.find("<details><summary>manifest</summary>"), std::string::npos);
  EXPECT_NE(html.find("data-axis=\"ms_order\""), std::string::npos);
  EXPECT_NE(html.find("class=\"band\""), std::string::npos);  // 2 seeds: min..max band
  EXPECT_NE(html.find(">never</text>"), std::string::npos);   // a threshold some method never reaches
}

TEST(ReportTest, OnlyPendingJobsAndNoReferences) {
  test::TempDir dir;
  json jobs = json::array();
  for (const char* method : {"volpath", "bdpt"}) {
    jobs.push_back({{"id", std::string("box.") + method + ".s1"},
                    {"scene", "box"},
                    {"method", method},
                    {"seed", 1},
                    {"sweep", json::object()},
                    {"scene_sweep", json::object()},
                    {"method_sweep", json::object()},
                    {"status", "pending"},
                    {"checkpoints", json::array()},
                    {"time_to_error", json::object()}});
  }
  std::ofstream(dir.path() / "results.json") << json{
      {"format", "haze-results-1"},
      {"name", "pending"},
      {"references", json::array()},
      {"jobs", jobs}}.dump();
  WriteReport(dir.path());
  const std::string html = test::ReadFileBytes(dir.path() / "report.html");
  EXPECT_EQ(ChartCounts(html), (std::map<std::string, int>{{"error-vs-time", 1}, {"speed-vs-accuracy", 1}}));
  EXPECT_NE(html.find("data-count=\"pending\">2 pending"), std::string::npos);
  EXPECT_NE(html.find("no reference yet"), std::string::npos);
  EXPECT_NE(html.find("No references yet."), std::string::npos);
  EXPECT_NE(html.find("no data yet"), std::string::npos);
  EXPECT_EQ(html.find("data:image"), std::string::npos);
}

TEST(ReportTest, ChartsSkipValuesTheyCannotDraw) {
  using report::ChartPoint;
  report::ChartSpec spec;
  spec.id = "c";
  spec.kind = "test";
  report::ChartSeries s;
  s.label = "s";
  s.color = "#000";
  s.marker = report::Marker::kCircle;
  s.points = {{NAN, 1}, {1, INFINITY}, {-1, 1}, {2, 0}, {1, 0.5}, {10, 0.05}, {3, NAN, true}};
  s.band_lo = {{1, NAN}, {10, 0.01}};
  s.band_hi = {{1, 1}, {10, 0.1}};
  spec.series = {s};
  spec.y_guides = {{NAN, "nan guide"}, {-1, "negative"}};
  spec.x_include = {NAN};
  const std::string svg = report::RenderChart(spec);
  EXPECT_EQ(NonFiniteAttributes("<svg><circle cx=\"-nan\" r=\"inf\"/></svg>").size(),
            2u);  // The check works.
  EXPECT_EQ(NonFiniteAttributes(svg), std::vector<std::string>{});
  EXPECT_NE(svg.find("4 point(s) not drawn"), std::string::npos) << svg;
  EXPECT_NE(svg.find(">never</text>"), std::string::npos);

  s.points = {{NAN, NAN}, {INFINITY, 1}};
  spec.series = {s};
  const std::string empty = report::RenderChart(spec);
  EXPECT_EQ(NonFiniteAttributes(empty), std::vector<std::string>{});
  EXPECT_NE(empty.find("no data yet"), std::string::npos);
}

TEST(ReportTest, MissingOrMalformedResultsNameTheFile) {
  test::TempDir dir;
  auto message = [&] {
    try {
      WriteReport(dir.path());
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  EXPECT_NE(message().find("results.json"), std::string::npos);
  dir.Write("results.json", "{\"format\": \"haze-results-1\", \"jobs\": [");
  EXPECT_NE(message().find("results.json"), std::string::npos);
  dir.Write("results.json", "{\"format\": \"haze-results-1\", \"jobs\": [{\"id\": 3}]}");
  EXPECT_NE(message().find("/jobs/0/id"), std::string::npos);
  dir.Write("results.json", "{\"jobs\": []}");
  EXPECT_NE(message().find("/format"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir.path() / "report.html"));
}

// ---- Headless Chromium.

int Shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

struct BrowserRun {
  int exit_code = -1;
  std::string dom, log;
};

// Each run gets a fresh profile; `timeout` bounds a hung browser.
BrowserRun RunChromium(const fs::path& work, const std::string& name, const std::string& mode) {
  const fs::path profile = work / ("profile-" + name);
  fs::create_directories(profile);
  const std::string out = (work / (name + ".out")).string(), log = (work / (name + ".log")).string();
  const std::string command =
      "timeout 60 /usr/bin/chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
      "--disable-background-networking --disable-component-update --disable-sync --hide-scrollbars "
      "--enable-logging=stderr --v=0 --user-data-dir='" +
      profile.string() + "' " + mode + " > '" + out + "' 2> '" + log + "'";
  BrowserRun run;
  run.exit_code = Shell(command);
  run.dom = test::ReadFileBytes(out);
  run.log = test::ReadFileBytes(log);
  return run;
}

// Lines in which Chromium reports a page console error (uncaught exception, CSP refusal).
std::string ConsoleErrors(const std::string& log) {
  std::istringstream lines(log);
  std::string line, errors;
  while (std::getline(lines, line))
    if (line.find("CONSOLE") != std::string::npos &&
        (line.find("Uncaught") != std::string::npos || line.find("Refused") != std::string::npos ||
         line.find("rror") != std::string::npos))
      errors += line + "\n";
  return errors;
}

TEST(ReportBrowserTest, RendersInHeadlessChromiumWithoutErrors) {
  if (!fs::exists("/usr/bin/chromium")) {
    const char* skip = std::getenv("HAZE_SKIP_BROWSER");
    if (skip && std::string(skip) == "1")
      GTEST_SKIP() << "HAZE_SKIP_BROWSER=1 and /usr/bin/chromium is missing";
    FAIL() << "/usr/bin/chromium not found: install the Debian package 'chromium' (scripts/setup.sh does), "
              "or set HAZE_SKIP_BROWSER=1 to skip this test";
  }
  test::TempDir dir;
  MakeResults(dir.path());
  WriteReport(dir.path());
  const fs::path report = dir.path() / "report.html";
  const std::string url = "file://" + report.string();

  const BrowserRun dom = RunChromium(dir.path(), "dom", "--dump-dom '" + url + "'");
  ASSERT_EQ(dom.exit_code, 0) << dom.log;
  EXPECT_NE(dom.dom.find("data-report-loaded=\"ok\""), std::string::npos) << "load handler did not run\n"
                                                                          << dom.log;
  EXPECT_EQ(dom.dom.find("data-report-errors=\""), std::string::npos)
      << dom.dom.substr(0, std::min<size_t>(dom.dom.size(), 600));
  EXPECT_EQ(ConsoleErrors(dom.log), "");
  EXPECT_EQ(ChartCounts(dom.dom), kExpectedCharts);

  // Negative control: the same checks must catch a script error, an undecodable image and an external
  // resource (refused by the report's Content-Security-Policy).
  std::string broken = test::ReadFileBytes(report);
  broken.insert(broken.rfind("</body>"),
                "<script>definitelyNotDefined();</script><img src=\"data:image/png;base64,iVBORw0KGgoAAAA\">"
                "<img src=\"https://example.invalid/x.png\">");
  const fs::path broken_path = dir.path() / "broken.html";
  std::ofstream(broken_path, std::ios::binary) << broken;
  const BrowserRun bad = RunChromium(dir.path(), "bad", "--dump-dom 'file://" + broken_path.string() + "'");
  ASSERT_EQ(bad.exit_code, 0) << bad.log;
  EXPECT_NE(bad.dom.find("data-report-loaded=\"errors\""), std::string::npos);
  EXPECT_NE(bad.dom.find("definitelyNotDefined"), std::string::npos);
  EXPECT_NE(bad.dom.find("cannot load &lt;img&gt;"), std::string::npos);
  EXPECT_NE(bad.dom.find("blocked https://example.invalid"), std::string::npos);
  EXPECT_NE(ConsoleErrors(bad.log), "");

  // A screenshot of real content: the right size and far from one flat colour.
  const fs::path shot = dir.path() / "shot.png";
  const BrowserRun screenshot = RunChromium(
      dir.path(), "shot", "--window-size=1280,2400 --screenshot='" + shot.string() + "' '" + url + "'");
  ASSERT_EQ(screenshot.exit_code, 0) << screenshot.log;
  ASSERT_TRUE(fs::exists(shot)) << screenshot.log;
  EXPECT_GT(fs::file_size(shot), 30000u);
  int w = 0, h = 0, n = 0;
  unsigned char* pixels = stbi_load(shot.c_str(), &w, &h, &n, 3);
  ASSERT_NE(pixels, nullptr);
  EXPECT_EQ(w, 1280);
  EXPECT_EQ(h, 2400);
  size_t differing = 0;
  for (size_t p = 0; p < static_cast<size_t>(w) * h; ++p)
    if (std::abs(pixels[3 * p] - pixels[0]) + std::abs(pixels[3 * p + 1] - pixels[1]) > 30) ++differing;
  stbi_image_free(pixels);
  EXPECT_GT(differing, static_cast<size_t>(w) * h / 50);
}

}  // namespace
}  // namespace haze
