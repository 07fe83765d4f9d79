// Compact encoding of a multiple-scattering table for files and caches.
//
// Per spatial cell the angular function S(cos theta, phi) is expanded in a
// 2D cosine basis (DCT-II over the bin centres, even in phi as the mirror
// symmetry requires). Coefficients are kept in zonal order (low frequencies
// first) until the cell's RMS reconstruction error falls below the larger
// of `tolerance` times the cell's own RMS value and the cell's statistical
// standard error (encoding photon noise is pointless): far from the source,
// where the field is nearly diffuse, one to a few coefficients remain; near
// it, up to the full resolution. Kept coefficients are quantised to 16 bits
// against a per-cell scale, and the quantisation error is part of the
// criterion. The byte stream is meant to be zstd-compressed by the file
// layer (table_file.h).
#pragma once

#include <cstdint>
#include <vector>

#include "mstables/ms_table.h"

namespace haze {

struct EncodedTable {
  std::vector<uint8_t> bytes;
  double rms_relative_error = 0;  // sqrt(sum err^2 / sum value^2) over all entries
  int64_t coefficients = 0;       // kept, over all cells
};

/// tolerance: target RMS error per cell relative to the cell's RMS value,
/// e.g. 0.01. cell_error: per-cell statistical error (TableBuildStats::
/// cell_error, same units as the table), or null.
EncodedTable EncodeTable(const MsTable& table, double tolerance,
                         const std::vector<float>* cell_error = nullptr);

/// Inverse of EncodeTable for a table of this definition. Throws
/// std::runtime_error if the bytes do not describe such a table.
MsTable DecodeTable(const TableDefinition& def, const std::vector<uint8_t>& bytes);

}  // namespace haze
