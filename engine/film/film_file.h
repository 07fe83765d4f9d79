// The partial film file (.hzf) that a shard writes and `haze merge` reads:
// a film's exact state (film.h, exact_sum.h), so that merged shards are the
// film of the unsplit job bit for bit.
//
//   "HAZEFLM1\n"
//   one line of JSON, then "\n": the header
//   zstd frame: the payload
//
// Header: format version, haze version, layout (width, height, order
// buckets, ms layer, "extra_layers": the extra layers' names; a file without
// that key, from before extra layers, has none), passes, discarded
// contributions, the caller's `meta` object (shards: job id, pass range,
// times), payload sizes with an XXH64 of the compressed and of the raw
// bytes, and an XXH64 of the header itself.
// Payload (little-endian): for the sums, then for the sums of squares, the
// top bin of every accumulator (int32) followed by its bins (int64). Every
// check runs before a film is returned: a corrupt or truncated file is an
// error naming the file, never a film.
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "engine/film/film.h"

namespace haze {

inline constexpr const char* kFilmFileMagic = "HAZEFLM1\n";
inline constexpr int kFilmFormatVersion = 1;

/// Writes `film` and `meta` (a JSON object) to `path`, atomically.
/// Throws std::runtime_error naming the file on I/O or compression failure.
void WriteFilmFile(const std::filesystem::path& path, const Film& film, const nlohmann::json& meta);

struct FilmFile {
  Film film;
  nlohmann::json meta;
};

/// Reads and verifies a film file. Throws std::runtime_error naming the file
/// and what is wrong with it.
FilmFile ReadFilmFile(const std::filesystem::path& path);

/// The header's `meta` object only (the payload is not read or checked).
nlohmann::json ReadFilmFileMeta(const std::filesystem::path& path);

}  // namespace haze
