// Conserving node values (mstables/cell_averages.h): the lookups'
// interpolant, integrated over each cell with the cell's own volume
// element, returns the cell averages it was made from.
#include "mstables/cell_averages.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "engine/core/rng.h"
#include "mstables/ms_table.h"

namespace haze {
namespace {

TEST(CellAverages, EachAxisOperatorIsInvertedExactly) {
  Rng rng(5, 0, 0);
  for (const bool rho : {true, false})
    for (const int n : {2, 3, 12, 48}) {
      TableGrid g;
      (rho ? g.n_rho : g.n_z) = n;
      (rho ? g.n_z : g.n_rho) = 1;
      g.n_cos = 1;
      g.n_phi = 1;
      std::vector<float> values(g.size());
      for (float& v : values) v = float(1 + rng.Uniform());
      const std::vector<float> averages = values;
      CellAveragesToNodes(g, values);
      const std::vector<double> nodes(values.begin(), values.end());
      for (int i = 0; i < n; ++i)
        EXPECT_NEAR(InterpolantCellAverage(nodes, i, rho), averages[size_t(i)], 1e-5)
            << (rho ? "rho" : "z") << " axis, n " << n << ", cell " << i;
    }
}

TEST(CellAverages, LookupsKeepEveryCellIntegral) {
  // A table of random positive cell averages (a rough field, the hardest
  // case), converted to node values; each cell's integral of
  // MsTable::Evaluate by a fine midpoint rule in (u, v), dV ~ u^3 |v| du dv,
  // at a direction bin's centre must be the average times the volume.
  TableDefinition def;
  def.source = SourceType::kSegment;  // singular factor 1: Evaluate is the interpolant itself
  def.grid.n_rho = 6;
  def.grid.n_z = 8;
  def.grid.n_cos = 2;
  def.grid.n_phi = 2;
  def.grid.extent = 10;
  const TableGrid& g = def.grid;
  Rng rng(9, 0, 0);
  std::vector<float> values(g.size());
  for (float& v : values) v = float(1 + rng.Uniform());
  const std::vector<float> averages = values;
  CellAveragesToNodes(g, values);
  const MsTable table(def, values);
  constexpr int kSub = 200;
  for (int ir = 0; ir < g.n_rho; ++ir)
    for (int iz = 0; iz < g.n_z; ++iz) {
      double integral = 0, volume = 0;
      for (int a = 0; a < kSub; ++a)
        for (int b = 0; b < kSub; ++b) {
          const double u = (ir + (a + 0.5) / kSub) / g.n_rho, v = 2 * (iz + (b + 0.5) / kSub) / g.n_z - 1;
          const double dvol = u * u * u * std::abs(v);
          integral += dvol * table.Evaluate(g.extent * u * u, g.extent * v * std::abs(v), g.CosCentre(1),
                                            g.PhiCentre(0));
          volume += dvol;
        }
      EXPECT_NEAR(integral / volume, averages[g.Index(ir, iz, 1, 0)], 2e-4) << "cell " << ir << ", " << iz;
    }
  // Not vacuous: the averages themselves, used as node values, miss.
  const MsTable naive(def, averages);
  double worst = 0;
  for (int ir = 0; ir < g.n_rho; ++ir)
    for (int iz = 0; iz < g.n_z; ++iz) {
      double integral = 0, volume = 0;
      for (int a = 0; a < 20; ++a)
        for (int b = 0; b < 20; ++b) {
          const double u = (ir + (a + 0.5) / 20) / g.n_rho, v = 2 * (iz + (b + 0.5) / 20) / g.n_z - 1;
          const double dvol = u * u * u * std::abs(v);
          integral += dvol * naive.Evaluate(g.extent * u * u, g.extent * v * std::abs(v), g.CosCentre(1),
                                            g.PhiCentre(0));
          volume += dvol;
        }
      worst = std::max(worst, std::abs(integral / volume - averages[g.Index(ir, iz, 1, 0)]));
    }
  EXPECT_GT(worst, 0.05);
}

}  // namespace
}  // namespace haze
