// The one hash of records, cache keys and file checksums: XXH64 (seed 0),
// written as 16 lowercase hex digits.
#pragma once

#include <xxhash.h>

#include <cstdint>
#include <cstdio>
#include <string>

namespace haze {

inline uint64_t Xxh64(const void* data, size_t size) { return XXH64(data, size, 0); }
inline uint64_t Xxh64(const std::string& s) { return Xxh64(s.data(), s.size()); }

inline std::string Hex64(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace haze
