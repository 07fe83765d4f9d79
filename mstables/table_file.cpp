#include "mstables/table_file.h"

#include <zstd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/util/atomic_file.h"
#include "engine/util/hash.h"
#include "engine/util/json_params.h"
#include "engine/util/version.h"
#include "mstables/table_builder.h"

namespace haze {
namespace {

using nlohmann::json;

// The codec's output is mostly quantised coefficients, so levels differ
// little (a default-grid g = 0.8 payload of 245 kB: 217 kB at level 3,
// 215 kB at 19), but 19 still runs at ~6 MB/s, nothing next to a build of
// tens of seconds, and decompression is as fast at any level.
constexpr int kZstdLevel = 19;
// Headers are a few hundred bytes; anything longer is not a header, and the
// bound keeps a garbage file from being read whole in search of a newline.
constexpr size_t kMaxHeaderBytes = 1 << 16;
constexpr const char* kHeaderChecksumKey = "header_xxh64";

[[noreturn]] void Fail(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

// JSON cannot hold NaN or Inf (nlohmann writes null); a statistic that is
// not finite (an empty table's relative error) is stored as null.
json Stat(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// -0 and +0 define the same table; only one may reach the key.
double Canonical(double v) { return v + 0.0; }

json DefinitionJson(const TableDefinition& def) {
  return {{"source", SourceName(def.source)},
          {"albedo", Canonical(def.albedo)},
          {"g", Canonical(def.g)},
          {"min_order", def.min_order},
          {"extent", Canonical(def.grid.extent)},
          {"grid",
           {{"n_rho", def.grid.n_rho},
            {"n_z", def.grid.n_z},
            {"n_cos", def.grid.n_cos},
            {"n_phi", def.grid.n_phi}}},
          {"photons", def.photons},
          {"seed", def.seed}};
}

// XXH64 of the canonical dump (sorted keys, shortest round-trip numbers)
// without the checksum field itself; parsing and dumping again reproduces it.
uint64_t HeaderChecksum(json header) {
  header.erase(kHeaderChecksumKey);
  return Xxh64(header.dump());
}

// Typed access by JSON pointer, with errors naming the pointer.
class HeaderView {
 public:
  HeaderView(const json& root, const std::string& path) : root_(root), path_(path) {}

  const json& At(const std::string& pointer) const {
    const json* node = &root_;
    size_t start = 1;
    while (start <= pointer.size()) {
      const size_t end = std::min(pointer.find('/', start), pointer.size());
      const std::string key = pointer.substr(start, end - start);
      const std::string so_far = pointer.substr(0, end);
      if (!node->is_object())
        Bad(pointer.substr(0, start - 1), "expected an object, got " + JsonTypeName(*node));
      const auto it = node->find(key);
      if (it == node->end()) Bad(so_far, "missing");
      node = &*it;
      start = end + 1;
    }
    return *node;
  }
  double Number(const std::string& pointer, bool allow_null = false) const {
    const json& v = At(pointer);
    if (allow_null && v.is_null()) return std::numeric_limits<double>::quiet_NaN();
    if (!v.is_number()) Bad(pointer, "expected a number, got " + JsonTypeName(v));
    return v.get<double>();
  }
  int64_t Integer(const std::string& pointer, int64_t lo, int64_t hi) const {
    const json& v = At(pointer);
    if (v.is_number_unsigned() && v.get<uint64_t>() > uint64_t(std::numeric_limits<int64_t>::max()))
      Bad(pointer, "out of range");
    if (!v.is_number_integer()) Bad(pointer, "expected an integer, got " + JsonTypeName(v));
    const int64_t i = v.get<int64_t>();
    if (i < lo || i > hi)
      Bad(pointer, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                       std::to_string(i));
    return i;
  }
  uint64_t Unsigned(const std::string& pointer) const {
    const json& v = At(pointer);
    if (!v.is_number_unsigned()) Bad(pointer, "expected an unsigned integer, got " + JsonTypeName(v));
    return v.get<uint64_t>();
  }
  std::string String(const std::string& pointer) const {
    const json& v = At(pointer);
    if (!v.is_string()) Bad(pointer, "expected a string, got " + JsonTypeName(v));
    return v.get<std::string>();
  }
  uint64_t Hex(const std::string& pointer) const {
    const std::string s = String(pointer);
    if (s.size() != 16 || s.find_first_not_of("0123456789abcdef") != std::string::npos)
      Bad(pointer, "expected 16 lower-case hex digits, got \"" + s + "\"");
    return std::stoull(s, nullptr, 16);
  }
  [[noreturn]] void Bad(const std::string& pointer, const std::string& what) const {
    Fail(path_, "malformed header: " + (pointer.empty() ? std::string("/") : pointer) + ": " + what);
  }

 private:
  const json& root_;
  const std::string& path_;
};

TableFileInfo ParseHeader(const json& header, const std::string& path) {
  const HeaderView h(header, path);
  if (!header.is_object()) h.Bad("", "expected an object, got " + JsonTypeName(header));
  TableFileInfo info;
  // The version first: a future format may lay out everything else differently.
  info.format_version = int(h.Integer("/format_version", 0, std::numeric_limits<int>::max()));
  if (info.format_version != kTableFormatVersion)
    Fail(path, "table format version " + std::to_string(info.format_version) + ", this haze reads version " +
                   std::to_string(kTableFormatVersion) + " (rebuild the table)");
  const uint64_t stored = h.Hex(std::string("/") + kHeaderChecksumKey);
  if (stored != HeaderChecksum(header))
    Fail(path, "header checksum mismatch (stored " + Hex64(stored) + ", computed " +
                   Hex64(HeaderChecksum(header)) + "): the header is corrupt");
  info.haze_version = h.String("/haze_version");

  TableDefinition& def = info.definition;
  const std::string source = h.String("/definition/source");
  if (source == "point") {
    def.source = SourceType::kPoint;
  } else if (source == "segment") {
    def.source = SourceType::kSegment;
  } else {
    h.Bad("/definition/source", "expected \"point\" or \"segment\", got \"" + source + "\"");
  }
  constexpr int64_t kMaxInt = std::numeric_limits<int>::max();
  def.albedo = h.Number("/definition/albedo");
  def.g = h.Number("/definition/g");
  def.min_order = int(h.Integer("/definition/min_order", 0, kMaxInt));
  def.grid.extent = h.Number("/definition/extent");
  def.grid.n_rho = int(h.Integer("/definition/grid/n_rho", 0, kMaxInt));
  def.grid.n_z = int(h.Integer("/definition/grid/n_z", 0, kMaxInt));
  def.grid.n_cos = int(h.Integer("/definition/grid/n_cos", 0, kMaxInt));
  def.grid.n_phi = int(h.Integer("/definition/grid/n_phi", 0, kMaxInt));
  def.photons = h.Integer("/definition/photons", 0, std::numeric_limits<int64_t>::max());
  def.seed = h.Unsigned("/definition/seed");
  try {
    ValidateDefinition(def);
  } catch (const std::invalid_argument& e) {
    h.Bad("/definition", e.what());
  }

  TableBuildStats& s = info.stats;
  s.inside_integral = h.Number("/build/inside_integral", true);
  s.outside_integral = h.Number("/build/outside_integral", true);
  s.dropped_integral = h.Number("/build/dropped_integral", true);
  s.total_se = h.Number("/build/total_se", true);
  s.relative_error = h.Number("/build/relative_error", true);
  s.seconds = h.Number("/build/seconds", true);

  info.tolerance = h.Number("/codec/tolerance");
  info.rms_relative_error = h.Number("/codec/rms_relative_error", true);
  info.coefficients = h.Integer("/codec/coefficients", 0, std::numeric_limits<int64_t>::max());

  const std::string compression = h.String("/payload/compression");
  if (compression != "zstd") h.Bad("/payload/compression", "expected \"zstd\", got \"" + compression + "\"");
  constexpr int64_t kMaxBytes = int64_t(1) << 40;
  info.compressed_bytes = h.Integer("/payload/compressed_bytes", 1, kMaxBytes);
  info.uncompressed_bytes = h.Integer("/payload/uncompressed_bytes", 1, kMaxBytes);
  info.payload_xxh64 = h.Hex("/payload/xxh64");
  info.compressed_xxh64 = h.Hex("/payload/compressed_xxh64");
  return info;
}

// Reads the magic and the header line; leaves `in` at the payload.
TableFileInfo ReadHeader(std::ifstream& in, const std::string& path) {
  const size_t magic_size = std::strlen(kTableFileMagic);
  std::string magic(magic_size, '\0');
  in.read(magic.data(), std::streamsize(magic_size));
  magic.resize(size_t(in.gcount()));
  if (magic != kTableFileMagic) {
    std::string shown;
    for (const char c : magic) shown += (c >= 32 && c < 127) ? std::string(1, c) : "?";
    Fail(path, "not a haze table file (bad magic \"" + shown + "\", expected \"HAZEMST1\")");
  }
  std::string line;
  for (int c; (c = in.get()) != '\n';) {
    if (c == std::char_traits<char>::eof()) Fail(path, "truncated header (no end of line)");
    if (line.size() == kMaxHeaderBytes)
      Fail(path, "malformed header: longer than " + std::to_string(kMaxHeaderBytes) + " bytes");
    line.push_back(char(c));
  }
  json header;
  try {
    header = json::parse(line);
  } catch (const json::parse_error& e) {
    Fail(path, std::string("malformed header: not JSON: ") + e.what());
  }
  TableFileInfo info = ParseHeader(header, path);
  info.payload_offset = int64_t(magic_size + line.size() + 1);
  return info;
}

std::vector<char> Compress(const std::vector<uint8_t>& raw, const std::string& path) {
  std::vector<char> packed(ZSTD_compressBound(raw.size()));
  const size_t packed_size = ZSTD_compress(packed.data(), packed.size(), raw.data(), raw.size(), kZstdLevel);
  if (ZSTD_isError(packed_size))
    Fail(path, std::string("zstd compression failed: ") + ZSTD_getErrorName(packed_size));
  packed.resize(packed_size);
  return packed;
}

std::ifstream Open(const std::string& path, TableFileInfo* info) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) Fail(path, "cannot read table file: " + ec.message());
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail(path, "cannot open table file");
  *info = ReadHeader(in, path);
  info->file_bytes = int64_t(size);
  return in;
}

}  // namespace

int64_t CompressedPayloadBytes(const EncodedTable& encoded) {
  return int64_t(Compress(encoded.bytes, "table payload").size());
}

const char* SourceName(SourceType source) { return source == SourceType::kPoint ? "point" : "segment"; }

bool SameDefinition(const TableDefinition& a, const TableDefinition& b) {
  return DefinitionJson(a) == DefinitionJson(b);
}

std::string DefinitionKey(const TableDefinition& def, double tolerance) {
  const json key = {{"format_version", kTableFormatVersion},
                    {"definition", DefinitionJson(def)},
                    {"tolerance", Canonical(tolerance)}};
  return Hex64(Xxh64(key.dump()));
}

void WriteTableFile(const std::string& path, const MsTable& table, const TableBuildStats& stats,
                    const EncodedTable& encoded, double tolerance) {
  const TableDefinition& def = table.definition();
  ValidateDefinition(def);
  if (!(tolerance > 0 && std::isfinite(tolerance)))
    throw std::invalid_argument("codec tolerance must be positive, got " + std::to_string(tolerance));
  if (encoded.bytes.empty()) throw std::invalid_argument(path + ": empty encoded table");

  const std::vector<uint8_t>& raw = encoded.bytes;
  const std::vector<char> packed = Compress(raw, path);

  json header = {{"format_version", kTableFormatVersion},
                 {"haze_version", kVersion},
                 {"definition", DefinitionJson(def)},
                 {"build",
                  {{"inside_integral", Stat(stats.inside_integral)},
                   {"outside_integral", Stat(stats.outside_integral)},
                   {"dropped_integral", Stat(stats.dropped_integral)},
                   {"total_se", Stat(stats.total_se)},
                   {"relative_error", Stat(stats.relative_error)},
                   {"seconds", Stat(stats.seconds)}}},
                 {"codec",
                  {{"tolerance", tolerance},
                   {"rms_relative_error", Stat(encoded.rms_relative_error)},
                   {"coefficients", encoded.coefficients}}},
                 {"payload",
                  {{"compression", "zstd"},
                   {"compressed_bytes", packed.size()},
                   {"uncompressed_bytes", raw.size()},
                   {"xxh64", Hex64(Xxh64(raw.data(), raw.size()))},
                   {"compressed_xxh64", Hex64(Xxh64(packed.data(), packed.size()))}}}};
  header[kHeaderChecksumKey] = Hex64(HeaderChecksum(header));
  const std::string head = std::string(kTableFileMagic) + header.dump() + "\n";

  // A full disk fails here, naming `path` and the reason, and not as a short file.
  WriteBytesAtomically(path, {head, std::string_view(packed.data(), packed.size())});
}

TableFileInfo ReadTableFileInfo(const std::string& path) {
  TableFileInfo info;
  Open(path, &info);
  return info;
}

MsTable ReadTableFile(const std::string& path, TableFileInfo* info_out) {
  TableFileInfo info;
  std::ifstream in = Open(path, &info);

  const int64_t available = info.file_bytes - info.payload_offset;
  if (available < info.compressed_bytes)
    Fail(path, "truncated payload: " + std::to_string(available) + " of " +
                   std::to_string(info.compressed_bytes) + " bytes");
  if (available > info.compressed_bytes)
    Fail(path, std::to_string(available - info.compressed_bytes) + " unexpected bytes after the payload");
  std::vector<char> packed(size_t(info.compressed_bytes));
  in.read(packed.data(), std::streamsize(packed.size()));
  if (in.gcount() != std::streamsize(packed.size())) Fail(path, "truncated payload (short read)");
  if (Xxh64(packed.data(), packed.size()) != info.compressed_xxh64)
    Fail(path, "checksum mismatch in the compressed payload: the file is corrupt");

  // The frame's own size must agree before anything is allocated for it.
  const unsigned long long frame_size = ZSTD_getFrameContentSize(packed.data(), packed.size());
  if (frame_size == ZSTD_CONTENTSIZE_ERROR || frame_size == ZSTD_CONTENTSIZE_UNKNOWN)
    Fail(path, "zstd: payload is not a zstd frame of known size");
  if (frame_size != static_cast<unsigned long long>(info.uncompressed_bytes))
    Fail(path, "zstd: frame holds " + std::to_string(frame_size) + " bytes, header says " +
                   std::to_string(info.uncompressed_bytes));
  std::vector<uint8_t> raw(size_t(info.uncompressed_bytes));
  const size_t n = ZSTD_decompress(raw.data(), raw.size(), packed.data(), packed.size());
  if (ZSTD_isError(n)) Fail(path, std::string("zstd: ") + ZSTD_getErrorName(n));
  if (n != raw.size())
    Fail(path, "zstd: decompressed " + std::to_string(n) + " bytes, expected " + std::to_string(raw.size()));
  if (Xxh64(raw.data(), raw.size()) != info.payload_xxh64)
    Fail(path, "checksum mismatch in the uncompressed payload: the file is corrupt");

  MsTable table;
  try {
    table = DecodeTable(info.definition, raw);
  } catch (const std::exception& e) {
    Fail(path, std::string("cannot decode the table: ") + e.what());
  }
  if (info_out) *info_out = info;
  return table;
}

}  // namespace haze
