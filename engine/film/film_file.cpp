#include "engine/film/film_file.h"

#include <zstd.h>

#include <bit>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "engine/util/atomic_file.h"
#include "engine/util/hash.h"
#include "engine/util/version.h"

namespace haze {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

static_assert(std::endian::native == std::endian::little, "film files are written little-endian");

// Films are mostly zero high bytes and empty tops: level 3 packs them well at
// hundreds of MB/s, so a shard's checkpoints stay cheap to write.
constexpr int kZstdLevel = 3;
constexpr size_t kMaxHeaderBytes = 1 << 20;
constexpr const char* kHeaderChecksumKey = "header_xxh64";

[[noreturn]] void Fail(const fs::path& path, const std::string& what) {
  throw std::runtime_error(path.string() + ": " + what);
}

uint64_t HeaderChecksum(json header) {
  header.erase(kHeaderChecksumKey);
  return Xxh64(header.dump());
}

template <typename T>
void Append(std::vector<uint8_t>& out, const std::vector<T>& v) {
  const size_t at = out.size();
  out.resize(at + v.size() * sizeof(T));
  if (!v.empty()) std::memcpy(out.data() + at, v.data(), v.size() * sizeof(T));
}

template <typename T>
std::vector<T> Take(const std::vector<uint8_t>& raw, size_t& at, size_t count, const fs::path& path) {
  if (raw.size() - at < count * sizeof(T)) Fail(path, "payload too short for its layout");
  std::vector<T> v(count);
  if (count) std::memcpy(v.data(), raw.data() + at, count * sizeof(T));
  at += count * sizeof(T);
  return v;
}

struct Header {
  json j;
  int64_t payload_offset = 0;
};

Header ReadHeader(std::ifstream& in, const fs::path& path) {
  const size_t magic_size = std::strlen(kFilmFileMagic);
  std::string magic(magic_size, '\0');
  in.read(magic.data(), std::streamsize(magic_size));
  if (in.gcount() != std::streamsize(magic_size) || magic != kFilmFileMagic)
    Fail(path, "not a haze film file (bad magic)");
  std::string line;
  for (char c; in.get(c) && c != '\n';) {
    line.push_back(c);
    if (line.size() > kMaxHeaderBytes) Fail(path, "header line too long");
  }
  if (!in) Fail(path, "truncated header");
  Header h;
  try {
    h.j = json::parse(line);
  } catch (const std::exception& e) {
    Fail(path, std::string("header is not JSON: ") + e.what());
  }
  if (!h.j.is_object() || !h.j.contains(kHeaderChecksumKey) || !h.j[kHeaderChecksumKey].is_string() ||
      h.j[kHeaderChecksumKey].get<std::string>() != Hex64(HeaderChecksum(h.j)))
    Fail(path, "header checksum mismatch: the file is corrupt");
  if (h.j.value("format_version", 0) != kFilmFormatVersion)
    Fail(path, "film format version " + h.j.value("format_version", json(nullptr)).dump() +
                   ", this haze reads " + std::to_string(kFilmFormatVersion));
  h.payload_offset = int64_t(magic_size + line.size() + 1);
  return h;
}

// The layout's "extra_layers": absent in files older than extra layers (none).
std::vector<std::string> ExtraLayers(const json& layout) {
  if (!layout.contains("extra_layers")) return {};
  const json& e = layout.at("extra_layers");
  const std::string what = "layout \"extra_layers\": ";
  if (!e.is_array()) throw std::invalid_argument(what + "expected an array of names, got " + e.type_name());
  // Each extra layer sizes the payload like an order bucket: the same bound.
  if (e.size() > 64) throw std::invalid_argument(what + std::to_string(e.size()) + " names, at most 64");
  std::vector<std::string> names;
  for (const json& name : e) {
    if (!name.is_string())
      throw std::invalid_argument(what + "expected names (strings), got " + name.type_name());
    names.push_back(name.get<std::string>());
  }
  return names;
}

}  // namespace

void WriteFilmFile(const fs::path& path, const Film& open_film, const json& meta) {
  const Film film = open_film.Closed();  // the open block entered: the state as it reads
  std::vector<uint8_t> raw;
  for (const ExactSums* s : {&film.sums(), &film.squares()}) {
    Append(raw, s->tops());
    Append(raw, s->bins());
  }
  std::vector<char> packed(ZSTD_compressBound(raw.size()));
  const size_t packed_size = ZSTD_compress(packed.data(), packed.size(), raw.data(), raw.size(), kZstdLevel);
  if (ZSTD_isError(packed_size))
    Fail(path, std::string("zstd compression failed: ") + ZSTD_getErrorName(packed_size));
  packed.resize(packed_size);

  const FilmLayout& l = film.layout();
  json header = {{"format_version", kFilmFormatVersion},
                 {"haze_version", kVersion},
                 {"layout",
                  {{"width", l.width()},
                   {"height", l.height()},
                   {"order_buckets", l.order_buckets()},
                   {"ms_layer", l.has_ms_layer()},
                   {"extra_layers", l.extra_layers()}}},
                 {"passes", film.passes()},
                 {"discarded", film.discarded()},
                 {"meta", meta.is_null() ? json::object() : meta},
                 {"payload",
                  {{"compression", "zstd"},
                   {"compressed_bytes", packed.size()},
                   {"uncompressed_bytes", raw.size()},
                   {"xxh64", Hex64(Xxh64(raw.data(), raw.size()))},
                   {"compressed_xxh64", Hex64(Xxh64(packed.data(), packed.size()))}}}};
  header[kHeaderChecksumKey] = Hex64(HeaderChecksum(header));
  const std::string head = std::string(kFilmFileMagic) + header.dump() + "\n";
  // A full disk fails here, naming `path` and the reason, not as a short file.
  WriteBytesAtomically(path, {head, std::string_view(packed.data(), packed.size())});
}

json ReadFilmFileMeta(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail(path, "cannot open film file");
  return ReadHeader(in, path).j.value("meta", json::object());
}

FilmFile ReadFilmFile(const fs::path& path) {
  std::error_code ec;
  const auto file_bytes = fs::file_size(path, ec);
  if (ec) Fail(path, "cannot read film file: " + ec.message());
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail(path, "cannot open film file");
  const Header h = ReadHeader(in, path);
  FilmLayout layout;
  int64_t passes = 0, discarded = 0, compressed = 0, uncompressed = 0;
  std::string xxh, compressed_xxh;
  try {
    const json& l = h.j.at("layout");
    const int width = l.at("width").get<int>(), height = l.at("height").get<int>();
    const int buckets = l.at("order_buckets").get<int>();
    // Bounds before anything is sized from them (the payload check follows).
    if (width < 1 || height < 1 || width > 1 << 16 || height > 1 << 16 || buckets < 1 || buckets > 64)
      Fail(path, "layout out of range: " + l.dump());
    const bool ms = l.at("ms_layer").get<bool>();
    const std::vector<std::string> extras = ExtraLayers(l);
    try {
      layout = FilmLayout(width, height, buckets, ms, extras);
    } catch (const std::invalid_argument& e) {  // the size is checked above: a bad name
      throw std::invalid_argument(std::string("layout \"extra_layers\": ") + e.what());
    }
    passes = h.j.at("passes").get<int64_t>();
    discarded = h.j.at("discarded").get<int64_t>();
    const json& p = h.j.at("payload");
    compressed = p.at("compressed_bytes").get<int64_t>();
    uncompressed = p.at("uncompressed_bytes").get<int64_t>();
    xxh = p.at("xxh64").get<std::string>();
    compressed_xxh = p.at("compressed_xxh64").get<std::string>();
  } catch (const std::exception& e) {
    Fail(path, std::string("bad header: ") + e.what());
  }
  const int64_t available = int64_t(file_bytes) - h.payload_offset;
  if (available != compressed)
    Fail(path, "payload is " + std::to_string(available) + " bytes, header says " +
                   std::to_string(compressed) + (available < compressed ? " (truncated)" : ""));
  std::vector<char> packed(static_cast<size_t>(compressed));
  in.read(packed.data(), std::streamsize(packed.size()));
  if (in.gcount() != std::streamsize(packed.size())) Fail(path, "truncated payload (short read)");
  if (Hex64(Xxh64(packed.data(), packed.size())) != compressed_xxh)
    Fail(path, "checksum mismatch in the compressed payload: the file is corrupt");
  const size_t values = size_t(layout.num_layers()) * size_t(layout.num_pixels()) * 3;
  const size_t expected = 2 * values * (sizeof(int32_t) + ExactSums::kBins * sizeof(int64_t));
  if (uint64_t(uncompressed) != expected)
    Fail(path, "payload of " + std::to_string(uncompressed) + " bytes does not fit the layout (" +
                   std::to_string(expected) + ")");
  if (ZSTD_getFrameContentSize(packed.data(), packed.size()) != static_cast<unsigned long long>(uncompressed))
    Fail(path, "zstd frame size does not match the header");
  std::vector<uint8_t> raw(expected);
  const size_t n = ZSTD_decompress(raw.data(), raw.size(), packed.data(), packed.size());
  if (ZSTD_isError(n) || n != raw.size()) Fail(path, "zstd: cannot decompress the payload");
  if (Hex64(Xxh64(raw.data(), raw.size())) != xxh)
    Fail(path, "checksum mismatch in the uncompressed payload: the file is corrupt");

  size_t at = 0;
  ExactSums sums(values), squares(values);
  try {
    for (ExactSums* s : {&sums, &squares}) {
      const std::vector<int32_t> tops = Take<int32_t>(raw, at, values, path);
      const std::vector<int64_t> bins = Take<int64_t>(raw, at, values * ExactSums::kBins, path);
      s->Restore(tops, bins);
    }
    return {Film::FromState(layout, passes, discarded, std::move(sums), std::move(squares)),
            h.j.value("meta", json::object())};
  } catch (const std::invalid_argument& e) {
    Fail(path, e.what());
  }
}

}  // namespace haze
