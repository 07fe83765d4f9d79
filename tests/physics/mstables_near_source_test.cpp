// The tables near the source on a coarse grid: the laterally integrated
// source term seen at normal view through a boundary at the source's start,
//   F(mu) = int_0^inf dz e^-z int d^2 x_perp S(x_perp, z, w_o), cos(w_o) = mu,
// of a segment table at albedo 0.5, g = 0.7, extent 192 mfp (cells up to
// 8 mfp wide; the field falls by e per mean free path near the source).
// Lookups used the cell averages as node values until the table format's
// version 2, and their F came out 4.3 % (mu = -1) to 10 % (mu = +1) high
// against an independent estimator; the conserving node values
// (mstables/cell_averages.h) keep every cell's integral.
#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <cstdio>
#include <utility>
#include <vector>

#include "engine/core/rng.h"
#include "engine/core/sampling.h"
#include "mstables/table_builder.h"

namespace haze::test {
namespace {

constexpr double kAlbedo = 0.5, kG = 0.7;
constexpr int kOrder = 3;

TableDefinition CoarseDefinition(uint64_t seed) {
  TableDefinition def;
  def.source = SourceType::kSegment;
  def.albedo = kAlbedo;
  def.g = kG;
  def.min_order = kOrder;
  def.photons = 1 << 17;
  def.seed = seed;
  def.grid.n_cos = 12;  // the default spatial grid; a coarser angular one keeps the build cheap
  def.grid.n_phi = 6;
  def.grid.extent = 192;
  return def;
}

// F of the table's lookups at the centre of cos bin `ic`: midpoint rule in
// the grid coordinates, 8 u-samples per rho cell and 8 z-samples per z cell
// (dV = 4 pi E^2 u^3 du dz per azimuth average), phi at the bin centres.
double LookedUpF(const MsTable& table, int ic) {
  const TableGrid& g = table.definition().grid;
  const double e = g.extent, cos_theta = g.CosCentre(ic);
  constexpr int kSub = 8;
  double f = 0;
  for (int iz = g.n_z / 2; iz < g.n_z; ++iz) {
    const double z0 = g.ZEdge(iz), z1 = g.ZEdge(iz + 1);
    for (int b = 0; b < kSub; ++b) {
      const double z = z0 + (z1 - z0) * (b + 0.5) / kSub;
      double lateral = 0;
      for (int k = 0; k < g.n_rho * kSub; ++k) {
        const double u = (k + 0.5) / (g.n_rho * kSub);
        double s = 0;
        for (int ip = 0; ip < g.n_phi; ++ip) s += table.Evaluate(e * u * u, z, cos_theta, g.PhiCentre(ip));
        lateral += s / g.n_phi * 4 * kPi * e * e * u * u * u / (g.n_rho * kSub);
      }
      f += lateral * std::exp(-z) * (z1 - z0) / kSub;
    }
  }
  return f;
}

struct Estimate {
  double mean = 0, se = 0;
};

// The same F by collisions, with neither cells nor a track-length
// estimator: each event of order >= m at depth z > 0 of a photon arriving
// along w adds albedo p(w . w_o) e^-z, w_o drawn uniformly in the cos bin
// and in azimuth (the lateral integral is the azimuthal average).
Estimate CollisionF(const TableGrid& g, int ic, int64_t photons) {
  constexpr int kBlocks = 16;
  std::vector<double> sum(kBlocks, 0.0), sum2(kBlocks, 0.0);
  tbb::parallel_for(0, kBlocks, [&](int b) {
    for (int64_t n = photons * b / kBlocks; n < photons * (b + 1) / kBlocks; ++n) {
      Rng rng(777, 3, uint64_t(n));
      double z = -std::log(1 - rng.Uniform()), contribution = 0;
      Vec3 w(0, 0, 1);
      for (int order = 1; order < 10000; ++order) {
        if (order >= kOrder && z > 0) {
          const double mu = -1 + 2 * (ic + rng.Uniform()) / g.n_cos, psi = 2 * kPi * rng.Uniform();
          const double s = std::sqrt(std::max(0.0, 1 - mu * mu));
          contribution += kAlbedo *
                          HenyeyGreenstein(Dot(w, Vec3(s * std::cos(psi), s * std::sin(psi), mu)), kG) *
                          std::exp(-z);
        }
        if (rng.Uniform() >= kAlbedo) break;  // analog absorption
        w = SampleHenyeyGreenstein(w, kG, {rng.Uniform(), rng.Uniform()});
        z += w.z * -std::log(1 - rng.Uniform());
      }
      sum[size_t(b)] += contribution;
      sum2[size_t(b)] += contribution * contribution;
    }
  });
  double s1 = 0, s2 = 0;
  for (int b = 0; b < kBlocks; ++b) {
    s1 += sum[size_t(b)];
    s2 += sum2[size_t(b)];
  }
  const double mean = s1 / double(photons);
  return {mean, std::sqrt(std::max(0.0, s2 / double(photons) - mean * mean) / double(photons))};
}

TEST(MsTablesNearSource, LateralIntegralOnACoarseGridMatchesCollisions) {
  // Eight tables of independent seeds: their mean is the estimate and their
  // spread its standard error (of every error source the photons bring).
  constexpr int kTables = 8;
  const TableGrid grid = CoarseDefinition(1).grid;
  // Looking back out (mu ~ -1) and along the source, with the old
  // reconstruction's error there (measured on the default angular grid).
  for (const auto& [ic, old_error] : {std::pair{0, 0.043}, std::pair{grid.n_cos - 1, 0.10}}) {
    std::vector<double> f(kTables);
    for (int t = 0; t < kTables; ++t)
      f[size_t(t)] = LookedUpF(BuildTable(CoarseDefinition(uint64_t(t) + 1)), ic);
    double mean = 0, var = 0;
    for (double x : f) mean += x / kTables;
    for (double x : f) var += (x - mean) * (x - mean) / (kTables - 1);
    const double table_se = std::sqrt(var / kTables);
    const Estimate reference = CollisionF(grid, ic, 1 << 22);
    const double combined = std::hypot(table_se, reference.se);
    std::printf("cos bin %d: tables %.6g +- %.2g, collisions %.6g +- %.2g, ratio %.4f\n", ic, mean, table_se,
                reference.mean, reference.se, mean / reference.mean);
    // 4 standard errors, plus 0.5 % for the quadrature and the angular bins
    // (the tables interpolate in cos between bin centres, the collision
    // estimate averages over the bin).
    EXPECT_NEAR(mean, reference.mean, 4 * combined + 0.005 * reference.mean)
        << "cos bin " << ic << ": tables " << mean << " +- " << table_se << ", collisions " << reference.mean
        << " +- " << reference.se << " (ratio " << mean / reference.mean << ")";
    // Not vacuous: the old reconstruction's error would be outside.
    EXPECT_LT(4 * combined + 0.005 * reference.mean, old_error * reference.mean) << "the test cannot tell";
  }
}

}  // namespace
}  // namespace haze::test
