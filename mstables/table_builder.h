// Fills a multiple-scattering table with an infinite-medium photon tracer
// in optical units (sigma_t = 1).
//
// Estimator: track length. Every flight of a photon that has had at least
// m - 1 events (so that an event on it would be the m-th or later) is cut at
// the table's cell boundaries and adds weight * length to its cell and
// direction bin: an unbiased estimate of the cell's integral of radiance
// L(x, w), from every cell a flight crosses, not only where it collides.
// The in-scattered term follows by one convolution with the phase function
// per cell, S_j = albedo * sum_i M_ji L_i, with M the bin-averaged HG phase
// normalised so that it conserves energy exactly. Deposits carry the
// table's singular factor at the flight's midpoint in the cell, so the cell
// averages are of the smooth factor * S. The table then stores node values
// at the cell centres whose interpolant has exactly those cell averages
// (cell_averages.h), not the averages themselves.
//
// Absorption is analog (Russian roulette with survival albedo at every
// event: cheaper per unit error than expected-value weights, which trace
// 3-4x more flights at albedo 0.99); photons beyond three extents from the
// source are stopped and their expected remaining track is booked as
// `dropped`. Photons are split into a fixed number of blocks, each with its
// own histogram, summed in block order: the table depends on the seed and
// photon count only, not on the thread count. The spread between blocks
// gives the table's error estimate, carried through to the node values
// (cell_averages.h), which hold somewhat more noise than the averages.
#pragma once

#include <cstdint>
#include <functional>

#include "mstables/ms_table.h"

namespace haze {

/// Called as photons complete (from worker threads, serialised).
using TableProgress = std::function<void(int64_t done, int64_t total)>;

/// Throws std::invalid_argument for an albedo outside (0, 1), |g| >= 1,
/// m < 2, a non-positive extent or photon count, or an empty grid.
MsTable BuildTable(const TableDefinition& def, TableBuildStats* stats = nullptr,
                   const TableProgress& progress = {});

void ValidateDefinition(const TableDefinition& def);

}  // namespace haze
