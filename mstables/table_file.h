// The multiple-scattering table file (.hzt): self-describing, checksummed,
// compressed.
//
//   "HAZEMST1\n"
//   one line of JSON, then "\n": the header
//   zstd frame: the EncodedTable bytes (table_codec.h)
//
// The header holds the format version, the full definition, the build
// statistics, the codec's tolerance and error, the payload's compressed and
// uncompressed sizes with an XXH64 of each, and an XXH64 of the header
// itself (over its canonical dump without that field), so that a flipped
// digit in the definition is caught as surely as one in the payload. Readers
// check everything before a table is used: a corrupt or truncated file is an
// error, never a table.
#pragma once

#include <cstdint>
#include <string>

#include "mstables/ms_table.h"
#include "mstables/table_codec.h"

namespace haze {

// 2: node values of a conserving interpolant (cell_averages.h); 1 held the
// cell averages themselves.
inline constexpr int kTableFormatVersion = 2;
inline constexpr const char* kTableFileMagic = "HAZEMST1\n";
inline constexpr const char* kTableFileExtension = ".hzt";

/// Everything the header says.
struct TableFileInfo {
  int format_version = 0;
  std::string haze_version;  // of the writer; informative
  TableDefinition definition;
  TableBuildStats stats;  // cell_error is not stored (the codec has used it)
  double tolerance = 0;   // codec tolerance the payload was encoded with
  double rms_relative_error = 0;
  int64_t coefficients = 0;
  int64_t compressed_bytes = 0, uncompressed_bytes = 0;
  uint64_t payload_xxh64 = 0;     // of the uncompressed payload
  uint64_t compressed_xxh64 = 0;  // of the zstd frame as stored
  int64_t payload_offset = 0;     // where the zstd frame starts
  int64_t file_bytes = 0;         // size on disk when read
};

/// Writes `table` (encoded as `encoded` with `tolerance`) and its build
/// statistics to `path`, atomically: readers see the old file or the new
/// one. Throws std::invalid_argument for an invalid definition or tolerance,
/// std::runtime_error naming the file on I/O or compression failure.
void WriteTableFile(const std::string& path, const MsTable& table, const TableBuildStats& stats,
                    const EncodedTable& encoded, double tolerance);

/// Reads and checks the header only (magic, JSON, version, every field);
/// does not touch the payload. Throws std::runtime_error naming the file.
TableFileInfo ReadTableFileInfo(const std::string& path);

/// Reads, verifies (sizes, both checksums, zstd, codec) and decodes a table.
/// Throws std::runtime_error naming the file and what is wrong.
MsTable ReadTableFile(const std::string& path, TableFileInfo* info = nullptr);

/// The size of `encoded`'s payload once zstd-compressed as WriteTableFile
/// compresses it (the file's size less its header).
int64_t CompressedPayloadBytes(const EncodedTable& encoded);

/// The cache key of a table: XXH64 over a canonical JSON dump of the
/// definition, the codec tolerance and the format version, as 16 hex digits.
std::string DefinitionKey(const TableDefinition& def, double tolerance);

/// Field-by-field equality of definitions (exact, as they round-trip).
bool SameDefinition(const TableDefinition& a, const TableDefinition& b);

/// "point" or "segment", as in files and on the command line.
const char* SourceName(SourceType source);

}  // namespace haze
