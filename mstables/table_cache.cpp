#include "mstables/table_cache.h"

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#include <spdlog/spdlog.h>

#include "mstables/gain_file.h"
#include "mstables/table_codec.h"
#include "mstables/table_file.h"

namespace haze {

TableCache::TableCache(std::string dir) : dir_(std::move(dir)) {
  if (dir_.empty()) throw std::invalid_argument("TableCache: empty directory name");
}

std::string TableCache::PathFor(const TableDefinition& def, double tolerance) const {
  return (std::filesystem::path(dir_) / (DefinitionKey(def, tolerance) + kTableFileExtension)).string();
}

MsTable TableCache::GetOrBuild(const TableDefinition& def, double tolerance, bool* built,
                               const TableProgress& progress) {
  ValidateDefinition(def);  // bad input is an error, not a cache miss
  const std::string path = PathFor(def, tolerance);
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) {
    try {
      TableFileInfo info;
      MsTable table = ReadTableFile(path, &info);
      // The key is a hash: check that the entry really is the table asked for.
      if (!SameDefinition(info.definition, def) || info.tolerance != tolerance)
        throw std::runtime_error(path + ": header describes a different table than its key");
      spdlog::debug("table cache: using {}", path);
      if (built) *built = false;
      return table;
    } catch (const std::runtime_error& e) {
      spdlog::warn("table cache: rebuilding a bad entry: {}", e.what());
    }
  }
  spdlog::debug("table cache: building {}", path);
  TableBuildStats stats;
  const MsTable fresh = BuildTable(def, &stats, progress);
  const EncodedTable encoded =
      EncodeTable(fresh, tolerance);  // error against the table itself, no noise floor
  WriteTableFile(path, fresh, stats, encoded, tolerance);
  if (built) *built = true;
  // Read back what was written: the same values a later hit returns, and a
  // check of the write itself.
  return ReadTableFile(path);
}

std::string TableCache::GainPathFor(const HalfspaceGainDefinition& def) const {
  return (std::filesystem::path(dir_) / ("gain-" + GainKey(def) + ".json")).string();
}

HalfspaceGain TableCache::GetOrBuildGain(const HalfspaceGainDefinition& def, bool* built) {
  const std::string path = GainPathFor(def);
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) {
    try {
      HalfspaceGain gain = ReadGainFile(path);
      if (GainKey(gain.definition()) != GainKey(def))
        throw std::runtime_error(path + ": the file describes a different gain than its key");
      if (built) *built = false;
      return gain;
    } catch (const std::runtime_error& e) {
      spdlog::warn("table cache: tracing a bad gain entry again: {}", e.what());
    }
  }
  HalfspaceGain gain(def);  // throws std::invalid_argument for a bad definition
  WriteGainFile(path, gain);
  if (built) *built = true;
  return gain;
}

std::string DefaultTableCacheDir() {
  namespace fs = std::filesystem;
  auto env = [](const char* name) -> std::string {
    const char* v = std::getenv(name);
    return v ? v : "";
  };
  fs::path dir;
  if (!env("HAZE_CACHE_DIR").empty()) {
    dir = env("HAZE_CACHE_DIR");
  } else if (!env("XDG_CACHE_HOME").empty()) {
    dir = fs::path(env("XDG_CACHE_HOME")) / "haze" / "tables";
  } else if (!env("HOME").empty()) {
    dir = fs::path(env("HOME")) / ".cache" / "haze" / "tables";
  } else {
    throw std::runtime_error("no table cache directory: set HAZE_CACHE_DIR (HOME is not set either)");
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec)
    throw std::runtime_error(dir.string() + ": cannot create the table cache directory: " + ec.message());
  return dir.string();
}

}  // namespace haze
