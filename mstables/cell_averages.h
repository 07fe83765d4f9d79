// From cell averages to the node values of a conserving interpolant.
//
// The photon tracer measures each spatial cell's average of the stored field
// (its integral over the cell's volume, divided by the volume). Lookups
// interpolate linearly in the grid coordinates (u, v) between cell centres
// (ms_table.h). Used directly as node values, averages make the interpolant
// too large wherever the field is convex across a cell: about +1 % in the
// laterally integrated segment field at albedo 0.5, g = 0.7 on a 24-mfp
// grid, +2.3 % at 96 mfp, +4.3 % at 192 (the cells grow with the extent).
// This solves, per axis, for node values whose interpolant has exactly the
// measured average over every cell, volume-weighted as the cells are: in
// rho with weight rho d rho ~ u^3 du, in z with |v| dv. The weights
// factorise, so the 2D problem is two 1D tridiagonal ones (one per rho line
// and per z line), each diagonally dominant (Thomas' algorithm is stable).
#pragma once

#include <vector>

#include "mstables/table_grid.h"

namespace haze {

/// Replaces cell averages by conserving node values, in place, for every
/// direction bin of a table laid out as TableGrid::Index.
void CellAveragesToNodes(const TableGrid& grid, std::vector<float>& values);

/// The variances of the node values CellAveragesToNodes makes from cell
/// averages of variances `variance` (per cell, one value for all the
/// cell's directions, each direction transformed alike), treating cells as
/// independent: Var(node) = sum over cells of (inverse-operator weight)^2
/// Var(average). In place.
void PropagateCellVariances(const TableGrid& grid, std::vector<double>& variance);

/// The volume-weighted average over cell `cell` of the clamped piecewise
/// linear interpolant of `nodes` (one value per cell centre) along one axis
/// of `n` cells: the forward operator CellAveragesToNodes inverts. `rho`:
/// the rho axis (weight u^3), else the z axis (weight |2c/n - 1|).
double InterpolantCellAverage(const std::vector<double>& nodes, int cell, bool rho);

}  // namespace haze
