// Unit tests of the table file format (mstables/table_file.h) and the table
// cache (mstables/table_cache.h): round trips, cache keys, and detection of
// every kind of damage a file can suffer (truncation, flipped bytes, wrong
// magic, garbage or mismatched headers).
#include <gtest/gtest.h>
#include <spdlog/spdlog.h>
#include <xxhash.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mstables/table_builder.h"
#include "mstables/table_cache.h"
#include "mstables/table_codec.h"
#include "mstables/table_file.h"
#include "tests/common/log_capture.h"
#include "tests/common/temp_dir.h"

namespace haze {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::LogCapture;
using test::TempDir;

constexpr double kTolerance = 0.01;

// Small enough that a build takes milliseconds.
TableDefinition SmallDefinition() {
  TableDefinition def;
  def.source = SourceType::kPoint;
  def.albedo = 0.9;
  def.g = 0.3;
  def.min_order = 3;
  def.grid.n_rho = 8;
  def.grid.n_z = 16;
  def.grid.n_cos = 4;
  def.grid.n_phi = 2;
  def.grid.extent = 10;
  def.photons = 2048;
  def.seed = 7;
  return def;
}

struct Built {
  MsTable table;
  TableBuildStats stats;
  EncodedTable encoded;
};

Built Build(const TableDefinition& def) {
  Built b;
  b.table = BuildTable(def, &b.stats);
  b.encoded = EncodeTable(b.table, kTolerance, &b.stats.cell_error);
  return b;
}

void WriteAll(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// Where the header line ends (the payload starts).
size_t PayloadOffset(const std::string& file) { return file.find('\n', 9) + 1; }

// Runs `read`, which must throw std::runtime_error mentioning `path` and `phrase`.
void ExpectFails(const std::function<void()>& read, const std::string& path, const std::string& phrase,
                 const std::string& context) {
  try {
    read();
    ADD_FAILURE() << context << ": accepted; expected an error saying \"" << phrase << "\"";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << context << ": message does not name the file: " << what;
    EXPECT_NE(what.find(phrase), std::string::npos)
        << context << ": message lacks \"" << phrase << "\": " << what;
  }
}

void ExpectReadFails(const std::string& path, const std::string& phrase, const std::string& context) {
  ExpectFails([&] { ReadTableFile(path); }, path, phrase, context);
}

class TableFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    built_ = Build(SmallDefinition());
    path_ = (dir_.path() / "t.hzt").string();
    WriteTableFile(path_, built_.table, built_.stats, built_.encoded, kTolerance);
    bytes_ = test::ReadFileBytes(path_);
  }
  // Rewrites the header through `edit`, with a valid header checksum (so the
  // reader gets past it to the field the test is about), keeping the payload.
  void EditHeader(const std::function<void(json&)>& edit) {
    const size_t offset = PayloadOffset(bytes_);
    json header = json::parse(bytes_.substr(9, offset - 10));
    edit(header);
    json without = header;
    without.erase("header_xxh64");
    const std::string dumped = without.dump();
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx",
                  static_cast<unsigned long long>(XXH64(dumped.data(), dumped.size(), 0)));
    if (header.contains("header_xxh64")) header["header_xxh64"] = hex;
    WriteAll(path_, "HAZEMST1\n" + header.dump() + "\n" + bytes_.substr(offset));
  }

  TempDir dir_;
  Built built_;
  std::string path_, bytes_;
};

TEST_F(TableFileTest, RoundTripGivesIdenticalValuesAndHeader) {
  TableFileInfo info;
  const MsTable read = ReadTableFile(path_, &info);
  const MsTable decoded = DecodeTable(SmallDefinition(), built_.encoded.bytes);
  EXPECT_TRUE(SameDefinition(read.definition(), SmallDefinition()));
  ASSERT_EQ(read.values().size(), decoded.values().size());
  EXPECT_EQ(read.values(), decoded.values()) << "the file holds exactly the encoded table";

  EXPECT_EQ(info.format_version, kTableFormatVersion);
  EXPECT_TRUE(SameDefinition(info.definition, SmallDefinition()));
  EXPECT_EQ(info.stats.inside_integral, built_.stats.inside_integral);
  EXPECT_EQ(info.stats.outside_integral, built_.stats.outside_integral);
  EXPECT_EQ(info.stats.dropped_integral, built_.stats.dropped_integral);
  EXPECT_EQ(info.stats.total_se, built_.stats.total_se);
  EXPECT_EQ(info.stats.relative_error, built_.stats.relative_error);
  EXPECT_EQ(info.stats.seconds, built_.stats.seconds);
  EXPECT_EQ(info.tolerance, kTolerance);
  EXPECT_EQ(info.rms_relative_error, built_.encoded.rms_relative_error);
  EXPECT_EQ(info.coefficients, built_.encoded.coefficients);
  EXPECT_EQ(info.uncompressed_bytes, int64_t(built_.encoded.bytes.size()));
  EXPECT_EQ(info.payload_xxh64, XXH64(built_.encoded.bytes.data(), built_.encoded.bytes.size(), 0));
  EXPECT_EQ(info.file_bytes, int64_t(bytes_.size()));
  EXPECT_EQ(info.payload_offset + info.compressed_bytes, info.file_bytes);

  const TableFileInfo header_only = ReadTableFileInfo(path_);
  EXPECT_TRUE(SameDefinition(header_only.definition, info.definition));
  EXPECT_EQ(header_only.compressed_xxh64, info.compressed_xxh64);

  // One readable header line after the magic, then the payload; no temporary files left.
  EXPECT_EQ(bytes_.substr(0, 9), "HAZEMST1\n");
  const json header = json::parse(bytes_.substr(9, PayloadOffset(bytes_) - 10));
  EXPECT_EQ(header["definition"]["source"], "point");
  EXPECT_EQ(header["payload"]["compression"], "zstd");
  EXPECT_EQ(dir_.Entries().size(), 1u);
}

TEST_F(TableFileTest, SegmentAndNonFiniteStatisticsRoundTrip) {
  TableDefinition def = SmallDefinition();
  def.source = SourceType::kSegment;
  Built b = Build(def);
  b.stats.relative_error = std::numeric_limits<double>::quiet_NaN();  // JSON has no NaN: stored as null
  WriteTableFile(path_, b.table, b.stats, b.encoded, kTolerance);
  TableFileInfo info;
  const MsTable read = ReadTableFile(path_, &info);
  EXPECT_EQ(read.definition().source, SourceType::kSegment);
  EXPECT_TRUE(std::isnan(info.stats.relative_error));
  EXPECT_EQ(read.values(), DecodeTable(def, b.encoded.bytes).values());
}

TEST(TableFile, DefinitionKeyChangesWithEveryDefiningField) {
  const TableDefinition base = SmallDefinition();
  const std::string key = DefinitionKey(base, kTolerance);
  ASSERT_EQ(key.size(), 16u);
  EXPECT_EQ(key.find_first_not_of("0123456789abcdef"), std::string::npos) << key;
  EXPECT_EQ(DefinitionKey(TableDefinition(base), kTolerance), key) << "a copy has the same key";
  // Pinned: a change of the canonical form silently orphans every cache
  // entry; if it is intended, bump kTableFormatVersion and update this.
  EXPECT_EQ(key, "ea7503236ebf2fca");

  std::vector<std::function<void(TableDefinition&)>> edits = {
      [](TableDefinition& d) { d.source = SourceType::kSegment; },
      [](TableDefinition& d) { d.albedo = 0.9000000001; },
      [](TableDefinition& d) { d.g = -0.3; },
      [](TableDefinition& d) { d.min_order = 4; },
      [](TableDefinition& d) { d.grid.extent = 10.5; },
      [](TableDefinition& d) { d.grid.n_rho = 9; },
      [](TableDefinition& d) { d.grid.n_z = 17; },
      [](TableDefinition& d) { d.grid.n_cos = 5; },
      [](TableDefinition& d) { d.grid.n_phi = 3; },
      [](TableDefinition& d) { d.photons = 2049; },
      [](TableDefinition& d) { d.seed = 8; },
  };
  std::set<std::string> keys = {key, DefinitionKey(base, 0.02)};
  EXPECT_EQ(keys.size(), 2u) << "the tolerance is part of the key";
  for (size_t i = 0; i < edits.size(); ++i) {
    TableDefinition d = base;
    edits[i](d);
    EXPECT_FALSE(SameDefinition(d, base)) << "edit " << i;
    EXPECT_TRUE(keys.insert(DefinitionKey(d, kTolerance)).second) << "edit " << i << " kept the key";
  }
  TableDefinition zero = base, negative_zero = base;
  zero.g = 0.0;
  negative_zero.g = -0.0;
  EXPECT_EQ(DefinitionKey(zero, kTolerance), DefinitionKey(negative_zero, kTolerance));
}

TEST_F(TableFileTest, TruncatedFileIsDetected) {
  const size_t payload = PayloadOffset(bytes_);
  struct Cut {
    size_t size;
    const char* phrase;
  };
  const std::vector<Cut> cuts = {
      {0, "bad magic"},
      {5, "bad magic"},
      {9, "truncated header"},
      {30, "truncated header"},
      {payload - 2, "truncated header"},
      {payload - 1, "truncated header"},
      {payload, "truncated payload"},
      {payload + 1, "truncated payload"},
      {(payload + bytes_.size()) / 2, "truncated payload"},
      {bytes_.size() - 1, "truncated payload"},
  };
  for (const Cut& cut : cuts) {
    WriteAll(path_, bytes_.substr(0, cut.size));
    ExpectReadFails(path_, cut.phrase, "cut at " + std::to_string(cut.size));
  }
  WriteAll(path_, bytes_ + "x");
  ExpectReadFails(path_, "unexpected bytes after the payload", "one byte appended");
}

TEST_F(TableFileTest, FlippedPayloadByteIsDetected) {
  const size_t payload = PayloadOffset(bytes_);
  for (const size_t at : {payload, payload + 7, (payload + bytes_.size()) / 2, bytes_.size() - 1}) {
    std::string damaged = bytes_;
    damaged[at] = char(damaged[at] ^ 0x10);
    WriteAll(path_, damaged);
    ExpectReadFails(path_, "checksum mismatch", "byte " + std::to_string(at) + " flipped");
  }
}

TEST_F(TableFileTest, FlippedHeaderDigitIsDetected) {
  const size_t at = bytes_.find("\"albedo\":0.9") + 11;  // the 9
  ASSERT_EQ(bytes_[at], '9');
  std::string damaged = bytes_;
  damaged[at] = '8';  // still valid JSON, a different table
  WriteAll(path_, damaged);
  ExpectReadFails(path_, "header checksum mismatch", "albedo 0.8");
  ExpectFails([&] { ReadTableFileInfo(path_); }, path_, "header checksum mismatch", "info, albedo 0.8");
}

TEST_F(TableFileTest, WrongMagicIsDetected) {
  WriteAll(path_, "HAZEMST2\n" + bytes_.substr(9));
  ExpectReadFails(path_, "bad magic", "HAZEMST2");
  WriteAll(path_, "\x89PNG\r\n\x1a\n" + bytes_.substr(8));
  ExpectReadFails(path_, "not a haze table file", "a PNG signature");
  ExpectFails([&] { ReadTableFileInfo(path_); }, path_, "bad magic", "info of a PNG");
}

TEST_F(TableFileTest, GarbageHeaderIsDetected) {
  WriteAll(path_, "HAZEMST1\n{\"format_version\": 2, oops\n" + bytes_.substr(PayloadOffset(bytes_)));
  ExpectReadFails(path_, "malformed header: not JSON", "not JSON");
  WriteAll(path_, "HAZEMST1\n" + std::string(100000, 'x'));
  ExpectReadFails(path_, "malformed header: longer than", "no newline");
  WriteAll(path_, "HAZEMST1\n[1, 2]\n");
  ExpectReadFails(path_, "malformed header: /: expected an object", "an array");

  EditHeader([](json& h) { h["format_version"] = 1; });
  ExpectReadFails(path_, "table format version 1, this haze reads version 2", "version 1");
  EditHeader([](json& h) { h["format_version"] = 3; });
  ExpectReadFails(path_, "table format version 3, this haze reads version 2", "version 3");
  EditHeader([](json& h) { h.erase("format_version"); });
  ExpectReadFails(path_, "malformed header: /format_version: missing", "no version");
  EditHeader([](json& h) { h.erase("header_xxh64"); });
  ExpectReadFails(path_, "malformed header: /header_xxh64: missing", "no header checksum");
  EditHeader([](json& h) { h["definition"]["albedo"] = "0.9"; });
  ExpectReadFails(path_, "malformed header: /definition/albedo: expected a number, got a string", "albedo");
  EditHeader([](json& h) { h["definition"]["grid"].erase("n_cos"); });
  ExpectReadFails(path_, "malformed header: /definition/grid/n_cos: missing", "n_cos");
  EditHeader([](json& h) { h["definition"]["grid"] = 3; });
  ExpectReadFails(path_, "malformed header: /definition/grid: expected an object", "grid");
  EditHeader([](json& h) { h["definition"]["source"] = "line"; });
  ExpectReadFails(path_, "malformed header: /definition/source: expected \"point\" or \"segment\"", "source");
  EditHeader([](json& h) { h["definition"]["albedo"] = 1.5; });
  ExpectReadFails(path_, "malformed header: /definition: multiple-scattering table: albedo", "albedo 1.5");
  EditHeader([](json& h) { h["payload"]["xxh64"] = "xyz"; });
  ExpectReadFails(path_, "malformed header: /payload/xxh64: expected 16 lower-case hex digits", "xxh64");
  EditHeader(
      [](json& h) { h["payload"]["compressed_bytes"] = h["payload"]["compressed_bytes"].get<int>() + 1; });
  ExpectReadFails(path_, "truncated payload", "size too large");
  EditHeader([](json& h) { h["payload"]["uncompressed_bytes"] = 12345; });
  ExpectReadFails(path_, "zstd: frame holds", "wrong uncompressed size");
  // A grid that disagrees with the payload: the codec refuses it.
  EditHeader([](json& h) { h["definition"]["grid"]["n_rho"] = 9; });
  ExpectReadFails(path_, "cannot decode the table", "grid mismatch");
}

TEST(TableFile, MissingFileNamesIt) {
  TempDir dir;
  const std::string path = (dir.path() / "absent.hzt").string();
  ExpectReadFails(path, "cannot read table file", "missing file");
}

// ---- TableCache ----------------------------------------------------------------------------------

TEST(TableCache, BuildsOnceThenLoads) {
  TempDir dir;
  TableCache cache((dir.path() / "cache").string());
  const TableDefinition def = SmallDefinition();
  const std::string path = cache.PathFor(def, kTolerance);
  EXPECT_EQ(fs::path(path).filename().string(), DefinitionKey(def, kTolerance) + ".hzt");

  bool built = false;
  int64_t last_done = 0;
  const MsTable first =
      cache.GetOrBuild(def, kTolerance, &built, [&](int64_t done, int64_t) { last_done = done; });
  EXPECT_TRUE(built);
  EXPECT_EQ(last_done, def.photons) << "the build reports progress";
  ASSERT_TRUE(fs::exists(path));
  EXPECT_EQ(first.values(), ReadTableFile(path).values()) << "a fresh build returns what it wrote";

  const auto written = fs::last_write_time(path);
  const MsTable second = cache.GetOrBuild(def, kTolerance, &built);
  EXPECT_FALSE(built);
  EXPECT_EQ(second.values(), first.values());
  EXPECT_EQ(fs::last_write_time(path), written) << "a hit does not rewrite";

  // Another tolerance is another entry.
  cache.GetOrBuild(def, 0.05, &built);
  EXPECT_TRUE(built);
  EXPECT_NE(cache.PathFor(def, 0.05), path);
}

TEST(TableCache, CorruptEntryIsRebuiltAndReplaced) {
  TempDir dir;
  TableCache cache(dir.str());
  const TableDefinition def = SmallDefinition();
  const std::string path = cache.PathFor(def, kTolerance);
  const MsTable fresh = cache.GetOrBuild(def, kTolerance);
  const std::string good = test::ReadFileBytes(path);

  const size_t payload = PayloadOffset(good);
  std::string flipped = good;
  flipped[payload + 3] = char(flipped[payload + 3] ^ 1);
  for (const std::string& damaged :
       {flipped, good.substr(0, payload + 10), good.substr(0, 20), std::string()}) {
    WriteAll(path, damaged);
    LogCapture log;
    bool built = false;
    const MsTable rebuilt = cache.GetOrBuild(def, kTolerance, &built);
    EXPECT_TRUE(built) << "damaged entry of " << damaged.size() << " bytes";
    EXPECT_EQ(rebuilt.values(), fresh.values());
    const std::string now = test::ReadFileBytes(path);
    // The same payload (builds are deterministic); only the build time in the header differs.
    EXPECT_TRUE(now.substr(PayloadOffset(now)) == good.substr(payload)) << "the entry is replaced";
    EXPECT_NE(log.Text().find(path), std::string::npos) << "the warning names the file: " << log.Text();
  }
}

TEST(TableCache, EntryOfAnotherDefinitionIsRebuilt) {
  TempDir dir;
  TableCache cache(dir.str());
  TableDefinition def = SmallDefinition(), other = SmallDefinition();
  other.seed = 99;
  const MsTable fresh = cache.GetOrBuild(def, kTolerance);
  cache.GetOrBuild(other, kTolerance);
  // A valid file in the wrong place (a hash collision, a copied file).
  fs::copy_file(cache.PathFor(other, kTolerance), cache.PathFor(def, kTolerance),
                fs::copy_options::overwrite_existing);
  LogCapture log;
  bool built = false;
  const MsTable rebuilt = cache.GetOrBuild(def, kTolerance, &built);
  EXPECT_TRUE(built);
  EXPECT_EQ(rebuilt.values(), fresh.values());
  EXPECT_NE(log.Text().find("different table"), std::string::npos) << log.Text();
}

TEST(TableCache, InvalidDefinitionIsAnErrorNotAMiss) {
  TempDir dir;
  TableCache cache(dir.str());
  TableDefinition def = SmallDefinition();
  def.albedo = 1;
  EXPECT_THROW(cache.GetOrBuild(def, kTolerance), std::invalid_argument);
  EXPECT_TRUE(dir.Entries().empty());
}

// Sets or clears an environment variable for the life of the object.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) {
      ::setenv(name, value, 1);
    } else {
      ::unsetenv(name);
    }
  }
  ~ScopedEnv() {
    if (old_) {
      ::setenv(name_, old_->c_str(), 1);
    } else {
      ::unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

TEST(TableCache, DefaultDirectoryFollowsTheEnvironment) {
  TempDir dir;
  const std::string haze = (dir.path() / "h").string(), xdg = (dir.path() / "x").string(),
                    home = (dir.path() / "home").string();
  {
    ScopedEnv a("HAZE_CACHE_DIR", haze.c_str()), b("XDG_CACHE_HOME", xdg.c_str()), c("HOME", home.c_str());
    EXPECT_EQ(DefaultTableCacheDir(), haze);
    EXPECT_TRUE(fs::is_directory(haze));
  }
  {
    ScopedEnv a("HAZE_CACHE_DIR", nullptr), b("XDG_CACHE_HOME", xdg.c_str()), c("HOME", home.c_str());
    EXPECT_EQ(DefaultTableCacheDir(), xdg + "/haze/tables");
    EXPECT_TRUE(fs::is_directory(xdg + "/haze/tables"));
  }
  {
    ScopedEnv a("HAZE_CACHE_DIR", ""), b("XDG_CACHE_HOME", nullptr), c("HOME", home.c_str());
    EXPECT_EQ(DefaultTableCacheDir(), home + "/.cache/haze/tables");
    EXPECT_TRUE(fs::is_directory(home + "/.cache/haze/tables"));
  }
}

}  // namespace
}  // namespace haze
