// The half-space gain file (halfspace_gain.h), for the table cache: one
// JSON document,
//   {"format": "haze-halfspace-gain-1", "haze_version", "definition": {albedo,
//    g, min_order, eta, extent, n_depth, n_mu, photons, seed},
//    "relative_error", "seconds", "gain": [n_depth x n_mu floats, depth-major],
//    "xxh64": XXH64 of the canonical dump of everything else}
// a few kilobytes. Written atomically; a reader checks the format, every
// field and the checksum, so a damaged file is an error, never a gain.
#pragma once

#include <string>

#include "mstables/halfspace_gain.h"

namespace haze {

/// Throws std::runtime_error naming the file on I/O failure.
void WriteGainFile(const std::string& path, const HalfspaceGain& gain);

/// Throws std::runtime_error naming the file and what is wrong.
HalfspaceGain ReadGainFile(const std::string& path);

/// The cache key of a gain: XXH64 of its canonical definition and the file
/// format, as 16 hex digits.
std::string GainKey(const HalfspaceGainDefinition& def);

}  // namespace haze
