// End-to-end tests of `haze tables build|info|slice`: outputs, the cache,
// bad input (exit code 2) and damaged files (exit code 1).
#include <stb/stb_image.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "engine/film/image_io.h"
#include "mstables/table_file.h"
#include "tests/common/run_haze.h"
#include "tests/common/temp_dir.h"

namespace haze {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

using test::CommandResult;
using test::RunHaze;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// A tiny grid keeps a build at a few milliseconds.
constexpr const char* kSmall = "--albedo 0.9 --g 0.3 --photons 2048 --extent 5 --grid 8 16 4 2 -q";

TEST(TablesCli, BuildInfoAndSliceOfADefaultGridTable) {
  TempDir dir;
  const std::string table = (dir.path() / "t.hzt").string();
  // The default grid (48 x 96 x 24 x 12) with few photons: about half a second.
  const auto build =
      RunHaze("tables build --albedo 0.9 --g 0.3 --source point --photons 4096 --extent 5 -q -o " + table);
  ASSERT_EQ(build.exit_code, 0) << build.output;
  for (const char* part :
       {"point table: albedo 0.9, g 0.3, m 3, extent 5 mfp, grid 48x96x24x12", "photons/s",
        "statistical error", "codec      RMS error", "energy     inside", "expected 8.1", "bytes (header"})
    EXPECT_TRUE(Contains(build.output, part)) << part << " missing in:\n" << build.output;
  ASSERT_TRUE(fs::exists(table));
  EXPECT_EQ(dir.Entries().size(), 1u) << "no temporary files left behind";

  const auto info = RunHaze("tables info " + table);
  ASSERT_EQ(info.exit_code, 0) << info.output;
  for (const char* part : {"format 2", "point table: albedo 0.9, g 0.3, m 3, extent 5 mfp",
                           "4096 photons, seed 1", "tolerance 1%", "zstd", "checksum   ok"})
    EXPECT_TRUE(Contains(info.output, part)) << part << " missing in:\n" << info.output;
  EXPECT_TRUE(Contains(info.output, DefinitionKey(ReadTableFileInfo(table).definition, 0.01))) << info.output;

  // EXR: the values of MsTable::Evaluate at pixel centres, rho to the right, +z at the top.
  const std::string exr = (dir.path() / "s.exr").string();
  const auto slice = RunHaze("tables slice " + table +
                             " --cos 0.5 --phi 1 --size 40 30 --rho-max 4 --z-range -1 2 -o " + exr);
  ASSERT_EQ(slice.exit_code, 0) << slice.output;
  const ImageFile image = ReadExr(exr);
  ASSERT_EQ(image.layers.size(), 1u);
  const ImageLayer& layer = image.layers[0];
  ASSERT_EQ(layer.width, 40);
  ASSERT_EQ(layer.height, 30);
  const MsTable t = ReadTableFile(table);
  for (const auto& [x, y] : {std::pair{0, 0}, {39, 0}, {0, 29}, {17, 11}, {39, 29}}) {
    const double rho = 4 * (x + 0.5) / 40, z = 2 - 3 * (y + 0.5) / 30;
    const float expected = float(t.Evaluate(rho, z, 0.5, 1));
    EXPECT_EQ(layer.rgb[3 * size_t(y * 40 + x)], expected) << x << ", " << y;
    EXPECT_EQ(layer.rgb[3 * size_t(y * 40 + x) + 2], expected) << "gray: R = G = B";
  }
  EXPECT_GT(t.Evaluate(0.1, 0.5, 0.5, 1), 0);

  // PNG: 8-bit log tone map.
  const std::string png = (dir.path() / "s.png").string();
  const auto slice_png = RunHaze("tables slice " + table + " --size 50 20 -o " + png);
  ASSERT_EQ(slice_png.exit_code, 0) << slice_png.output;
  EXPECT_TRUE(Contains(slice_png.output, "log tone map")) << slice_png.output;
  int w = 0, h = 0, n = 0;
  unsigned char* pixels = stbi_load(png.c_str(), &w, &h, &n, 3);
  ASSERT_NE(pixels, nullptr);
  EXPECT_EQ(w, 50);
  EXPECT_EQ(h, 20);
  int brightest = 0;
  for (int i = 0; i < w * h * 3; ++i) brightest = std::max(brightest, int(pixels[i]));
  stbi_image_free(pixels);
  EXPECT_EQ(brightest, 255) << "the maximum maps to white";
}

TEST(TablesCli, BothSourcesGoToSuffixedFiles) {
  TempDir dir;
  const auto r = RunHaze(std::string("tables build ") + kSmall + " -o " + (dir.path() / "milk.hzt").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir.path() / "milk.point.hzt"));
  EXPECT_TRUE(fs::exists(dir.path() / "milk.segment.hzt"));
  EXPECT_FALSE(fs::exists(dir.path() / "milk.hzt"));
  const auto info = RunHaze("tables info " + (dir.path() / "milk.segment.hzt").string());
  EXPECT_EQ(info.exit_code, 0) << info.output;
  EXPECT_TRUE(Contains(info.output, "segment table: albedo 0.9, g 0.3, m 3, extent 5 mfp, grid 8x16x4x2"))
      << info.output;

  const auto help = RunHaze("tables build --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_TRUE(Contains(help.output, ".point/.segment")) << help.output;
}

// --sweep: one row per tolerance (tolerance %, coefficients/cell, bytes,
// table error %, lookup error %). The codec's criterion is per cell, so the
// whole table's RMS error stays within each tolerance, and a looser one
// never takes more bytes or coefficients.
TEST(TablesCli, SweepReportsSizeAgainstErrorWithinEachTolerance) {
  TempDir dir;
  const auto r = RunHaze(
      "tables build --albedo 0.9 --g 0.8 --source point --photons 20000 --extent 5 --grid 8 16 12 6 -q "
      "--sweep 0.001 0.01 0.1 -o " +
      (dir.path() / "t.hzt").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_TRUE(Contains(r.output, "size vs error")) << r.output;
  std::istringstream lines(r.output.substr(r.output.find("size vs error")));
  std::string line;
  std::getline(lines, line);  // the title
  std::getline(lines, line);  // the column names
  struct RowValues {
    double tolerance, coefficients, bytes, table_error, lookup_error;
  };
  std::vector<RowValues> rows;
  for (int i = 0; i < 3 && std::getline(lines, line); ++i) {
    RowValues v{};
    ASSERT_EQ(std::sscanf(line.c_str(), " %lf%% %lf %lf %lf%% %lf%%", &v.tolerance, &v.coefficients, &v.bytes,
                          &v.table_error, &v.lookup_error),
              5)
        << line;
    rows.push_back(v);
  }
  ASSERT_EQ(rows.size(), 3u) << r.output;
  const double tolerances[] = {0.1, 1, 10};  // per cent
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_DOUBLE_EQ(rows[i].tolerance, tolerances[i]);
    EXPECT_LE(rows[i].table_error, rows[i].tolerance) << r.output;
    EXPECT_GE(rows[i].lookup_error, 0);
    EXPECT_LE(rows[i].coefficients, 12 * 6);
    if (i > 0) {
      EXPECT_LE(rows[i].coefficients, rows[i - 1].coefficients) << r.output;
      EXPECT_LE(rows[i].bytes, rows[i - 1].bytes) << r.output;
    }
  }
  // Not vacuous: at g = 0.8 the tightest tolerance keeps several lobes per cell.
  EXPECT_GT(rows[0].coefficients, 2 * rows[2].coefficients) << r.output;

  const auto cached = RunHaze(std::string("tables build --source point ") + kSmall + " --sweep 0.01",
                              "HAZE_CACHE_DIR=" + (dir.path() / "cache").string());
  EXPECT_EQ(cached.exit_code, 2) << cached.output;
  EXPECT_TRUE(Contains(cached.output, "--sweep needs -o")) << cached.output;
}

TEST(TablesCli, BuildWithoutOutputUsesTheCache) {
  TempDir dir;
  const std::string env = "HAZE_CACHE_DIR=" + (dir.path() / "cache").string();
  const auto first = RunHaze(std::string("tables build --source point ") + kSmall, env);
  ASSERT_EQ(first.exit_code, 0) << first.output;
  EXPECT_TRUE(Contains(first.output, "cache      wrote " + (dir.path() / "cache").string())) << first.output;
  const auto second = RunHaze(std::string("tables build --source point ") + kSmall, env);
  ASSERT_EQ(second.exit_code, 0) << second.output;
  EXPECT_TRUE(Contains(second.output, "cache      up to date")) << second.output;
  EXPECT_EQ(dir.Entries().size(), 2u) << "the cache directory and one table";
}

TEST(TablesCli, BadInputExitsWithCode2) {
  TempDir dir;
  const std::string out = (dir.path() / "t.hzt").string();
  struct Case {
    std::string args, message;
  };
  const std::vector<Case> cases = {
      {"--albedo 1.2 --g 0", "multiple-scattering table: albedo must be in (0, 1), got 1.2"},
      {"--albedo 0.9 --g 1", "|g| must be < 1, got 1"},
      {"--albedo 0.9 --g 0 --order 1", "m must be >= 2"},
      {"--albedo 0.9 --g 0 --extent -3", "extent must be positive"},
      {"--albedo 0.9 --g 0 --source line", "--source: expected point, segment or both"},
      {"--albedo 0.9 --g 0 --tolerance 0", "--tolerance"},
      {"--albedo 0.9 --g 0 --sweep 0.01 1.5", "--sweep: expected tolerances in (0, 1)"},
  };
  for (const Case& c : cases) {
    const auto r = RunHaze("tables build " + c.args + " --photons 100 -o " + out);
    EXPECT_EQ(r.exit_code, 2) << c.args << ":\n" << r.output;
    EXPECT_TRUE(Contains(r.output, c.message)) << c.args << ":\n" << r.output;
  }
  EXPECT_TRUE(dir.Entries().empty()) << "bad input writes nothing";

  const auto missing = RunHaze("tables info " + out);
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
  EXPECT_TRUE(Contains(missing.output, out + ": no such table file")) << missing.output;

  ASSERT_EQ(RunHaze(std::string("tables build --source point ") + kSmall + " -o " + out).exit_code, 0);
  const auto bad_slice = RunHaze("tables slice " + out + " --cos 2 -o " + (dir.path() / "s.png").string());
  EXPECT_EQ(bad_slice.exit_code, 2) << bad_slice.output;
  EXPECT_TRUE(Contains(bad_slice.output, "--cos")) << bad_slice.output;
  const auto bad_ext = RunHaze("tables slice " + out + " -o " + (dir.path() / "s.jpg").string());
  EXPECT_EQ(bad_ext.exit_code, 2) << bad_ext.output;
}

TEST(TablesCli, DamagedFileFailsWithCode1) {
  TempDir dir;
  const std::string table = (dir.path() / "t.hzt").string();
  ASSERT_EQ(RunHaze(std::string("tables build --source point ") + kSmall + " -o " + table).exit_code, 0);
  std::string bytes;
  {
    std::ifstream in(table, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    bytes = ss.str();
  }
  bytes[bytes.size() - 5] = char(bytes[bytes.size() - 5] ^ 0x40);
  std::ofstream(table, std::ios::binary | std::ios::trunc) << bytes;

  const auto info = RunHaze("tables info " + table);
  EXPECT_EQ(info.exit_code, 1) << info.output;
  EXPECT_TRUE(Contains(info.output, "point table: albedo 0.9")) << "the header is still shown:\n"
                                                                << info.output;
  EXPECT_TRUE(Contains(info.output, "checksum   FAILED")) << info.output;
  EXPECT_TRUE(Contains(info.output, table + ": checksum mismatch")) << info.output;

  const std::string png = (dir.path() / "s.png").string();
  const auto slice = RunHaze("tables slice " + table + " -o " + png);
  EXPECT_EQ(slice.exit_code, 1) << slice.output;
  EXPECT_TRUE(Contains(slice.output, "checksum mismatch")) << slice.output;
  EXPECT_FALSE(fs::exists(png));
}

}  // namespace
}  // namespace haze
