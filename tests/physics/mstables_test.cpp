// Multiple-scattering tables against closed forms (energy identities),
// published transport (Case & Zweifel's infinite-medium point source) and an
// independent Monte Carlo estimator (collisions in a small ball, in world
// units, which also checks the sigma_t scaling of lookups).
#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "engine/core/frame.h"
#include "engine/core/rng.h"
#include "engine/core/sampling.h"
#include "mstables/table_builder.h"
#include "mstables/table_codec.h"

namespace haze::test {
namespace {

TableDefinition SmallDefinition(SourceType source, double albedo, double g, int m, int64_t photons) {
  TableDefinition def;
  def.source = source;
  def.albedo = albedo;
  def.g = g;
  def.min_order = m;
  def.photons = photons;
  def.grid.n_rho = 32;
  def.grid.n_z = 64;
  def.grid.n_cos = 12;
  def.grid.n_phi = 6;
  def.grid.extent = 20;
  return def;
}

// Integral of the looked-up field over the table's domain and all
// directions: midpoint rule with 3 x 3 samples per cell in the (u, v) grid
// coordinates (dV = 8 pi E^3 u^3 |v| du dv), directions at bin centres.
double IntegrateTable(const MsTable& table) {
  const TableGrid& g = table.definition().grid;
  const double e = g.extent;
  double sum = 0;
  constexpr int kSub = 3;
  for (int ir = 0; ir < g.n_rho; ++ir)
    for (int iz = 0; iz < g.n_z; ++iz)
      for (int a = 0; a < kSub; ++a)
        for (int b = 0; b < kSub; ++b) {
          const double u = (ir + (a + 0.5) / kSub) / g.n_rho;
          const double v = 2.0 * (iz + (b + 0.5) / kSub) / g.n_z - 1.0;
          const double du = 1.0 / (g.n_rho * kSub), dv = 2.0 / (g.n_z * kSub);
          const double dvol = 8 * kPi * e * e * e * u * u * u * std::abs(v) * du * dv;
          double angular = 0;
          for (int ic = 0; ic < g.n_cos; ++ic)
            for (int ip = 0; ip < g.n_phi; ++ip)
              angular += table.Evaluate(e * u * u, e * v * std::abs(v), g.CosCentre(ic), g.PhiCentre(ip));
          sum += dvol * angular * 2 * g.HalfBinSolidAngle();
        }
  return sum;
}

TEST(MsTables, EnergyIdentities) {
  // Integral of P_m = albedo^(m-1) / (1 - albedo), of R_m = albedo^m / (1 - albedo)
  // (PHYSICS.md); the part beyond the extent is tracked by the builder.
  for (SourceType source : {SourceType::kPoint, SourceType::kSegment}) {
    for (double albedo : {0.5, 0.9, 0.99}) {
      for (double g : {0.0, 0.7}) {
        const TableDefinition def = SmallDefinition(source, albedo, g, 3, 1 << 13);
        TableBuildStats stats;
        const MsTable table = BuildTable(def, &stats);
        const double inside = IntegrateTable(table);
        const double expected = ExpectedIntegral(def);
        const std::string what = std::string(source == SourceType::kPoint ? "point" : "segment") +
                                 " albedo " + std::to_string(albedo) + " g " + std::to_string(g);
        EXPECT_NEAR(inside, stats.inside_integral, 0.01 * expected) << what << ": table vs tracked";
        // The 1%, plus the photons' own noise (4 standard errors).
        EXPECT_NEAR(inside + stats.outside_integral + stats.dropped_integral, expected,
                    0.01 * expected + 4 * stats.total_se)
            << what << " (inside " << inside << ", outside " << stats.outside_integral << ", dropped "
            << stats.dropped_integral << ", se " << stats.total_se << ")";
      }
    }
  }
}

// 4 pi r^2 phi(r) of Case & Zweifel's isotropic unit point source in an
// infinite isotropically scattering medium (tests/data/reference/infinite_point.tsv).
struct CaseZweifelRow {
  double albedo;
  std::vector<double> radius, value;
};

std::vector<CaseZweifelRow> ReadCaseZweifel() {
  std::ifstream in(std::string(HAZE_SOURCE_DIR) + "/tests/data/reference/infinite_point.tsv");
  std::vector<CaseZweifelRow> rows;
  std::string line;
  const std::vector<double> radius{0.1, 0.5, 1, 2, 5, 10};  // the header's columns
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    CaseZweifelRow row;
    double nu0;
    fields >> row.albedo >> nu0;
    row.radius = radius;
    for (size_t i = 0; i < radius.size(); ++i) {
      double v;
      fields >> v;
      row.value.push_back(v);
    }
    rows.push_back(row);
  }
  return rows;
}

TEST(MsTables, PointSourceMatchesCaseZweifel) {
  // With m = 2 and g = 0 the point table's source event is an isotropic unit
  // point source and S_2 = albedo phi / (4 pi), uncollided light included.
  const auto rows = ReadCaseZweifel();
  ASSERT_FALSE(rows.empty()) << "tests/data/reference/infinite_point.tsv not found";
  for (const CaseZweifelRow& row : rows) {
    TableDefinition def;
    def.source = SourceType::kPoint;
    def.albedo = row.albedo;
    def.g = 0;
    def.min_order = 2;
    def.photons = 1 << 17;
    def.grid.extent = 20;
    def.grid.n_cos = 4;  // the field is isotropic in w_o here
    def.grid.n_phi = 2;
    TableBuildStats stats;
    const MsTable table = BuildTable(def, &stats);
    for (size_t k = 0; k < row.radius.size(); ++k) {
      const double r = row.radius[k];
      // Several points on the sphere of radius r, all directions; the
      // table's standard error from its cells (stored = r^2 S for m = 2).
      double sum = 0, se2 = 0;
      int n = 0;
      for (double mu : {-0.8, -0.3, 0.2, 0.7}) {
        const double rho = r * std::sqrt(1 - mu * mu), z = r * mu;
        const int cell = table.definition().grid.RhoCell(rho) * def.grid.n_z + def.grid.ZCell(z);
        for (double cos_o : {-0.6, 0.0, 0.6}) {
          sum += 16 * kPi * kPi * r * r * table.Evaluate(rho, z, cos_o, 1.0) / row.albedo;
          ++n;
        }
        // Directions in one cell share its photons: its error counts whole.
        const double se = 16 * kPi * kPi * stats.cell_error[size_t(cell)] / row.albedo;
        se2 += se * se;
      }
      const double value = sum / n, se = std::sqrt(se2) / 4;
      // Besides noise: the stored cell averages of r^2 S differ from its
      // point values by about h^2 |f''| / 8, under 1.5% at these radii for
      // the default grid (h is the local cell size).
      EXPECT_NEAR(value, row.value[k], 4 * se + 0.015 * row.value[k])
          << "albedo " << row.albedo << " r " << r << " (se " << se << ")";
    }
  }
}

// An estimator independent of the builder's: photons traced in world units
// (extinction sigma_t) with analog absorption, from a source at p with axis
// d; S at each probe x toward w_o from the collisions of order >= m inside
// a ball of radius eps around x (the collision estimator):
//   S ~ albedo / (V_ball N) * sum of p_HG(w_in . w_o).
// A finite `length` restricts the segment source's events to [0, length].
struct Probe {
  Vec3 x, w_o;
  double mean = 0, se = 0;
};

void EstimateByCollisions(SourceType source, double albedo, double g, int m, double sigma_t, const Vec3& p,
                          const Vec3& d, double length, int64_t photons, double eps,
                          std::vector<Probe>& probes) {
  const double stop_radius = 40 / sigma_t;
  constexpr int kBlocks = 16;  // fixed: sums do not depend on the thread count
  std::vector<std::vector<double>> sum(kBlocks, std::vector<double>(probes.size(), 0.0)), sum2 = sum;
  tbb::parallel_for(0, kBlocks, [&](int b) {
    std::vector<double> mine(probes.size());
    for (int64_t n = photons * b / kBlocks; n < photons * (b + 1) / kBlocks; ++n) {
      Rng rng(12345, 7, uint64_t(n));
      std::fill(mine.begin(), mine.end(), 0.0);
      Vec3 pos = p;
      bool alive = true;
      if (source == SourceType::kSegment) {
        const double s = -std::log(1 - rng.Uniform()) / sigma_t;
        alive = s < length && rng.Uniform() < albedo;  // the ray's event scatters with probability albedo
        pos = p + d * s;
      }
      Vec3 w = SampleHenyeyGreenstein(d, g, {rng.Uniform(), rng.Uniform()});
      for (int order = 2; alive; ++order) {
        pos += w * (-std::log(1 - rng.Uniform()) / sigma_t);
        if (LengthSquared(pos - p) > stop_radius * stop_radius) break;
        if (order >= m)
          for (size_t k = 0; k < probes.size(); ++k)
            if (LengthSquared(pos - probes[k].x) < eps * eps)
              mine[k] += albedo * HenyeyGreenstein(Dot(w, probes[k].w_o), g);
        alive = rng.Uniform() < albedo;
        w = SampleHenyeyGreenstein(w, g, {rng.Uniform(), rng.Uniform()});
      }
      for (size_t k = 0; k < probes.size(); ++k) {
        sum[size_t(b)][k] += mine[k];
        sum2[size_t(b)][k] += mine[k] * mine[k];
      }
    }
  });
  const double volume = 4.0 / 3.0 * kPi * eps * eps * eps, nn = double(photons);
  for (size_t k = 0; k < probes.size(); ++k) {
    double s1 = 0, s2 = 0;
    for (int b = 0; b < kBlocks; ++b) {
      s1 += sum[size_t(b)][k];
      s2 += sum2[size_t(b)][k];
    }
    const double mean = s1 / nn;
    probes[k].mean = mean / volume;
    probes[k].se = std::sqrt(std::max(0.0, s2 / nn - mean * mean) / nn) / volume;
  }
}

// Standard error of a world-space lookup from the table's cell errors.
double LookupError(const MsTable& table, const TableBuildStats& stats, const Vec3& p, const Vec3& d,
                   double sigma_t, const Vec3& x) {
  const TableDefinition& def = table.definition();
  const Vec3 v = (x - p) * sigma_t;
  const double z = Dot(v, d), rho = Length(v - d * z);
  const size_t cell = size_t(def.grid.RhoCell(rho) * def.grid.n_z + def.grid.ZCell(z));
  return sigma_t * sigma_t * sigma_t * stats.cell_error[cell] /
         SingularFactor(def.source, def.min_order, rho, z);
}

TEST(MsTables, LookupsMatchAnIndependentEstimateAtEverySigmaT) {
  // Probes in optical units around a tilted source axis (segment probes at
  // least 0.6 mean free paths off the axis, where the field is smooth over
  // the ball). The independent estimate runs in world units at sigma_t = 2;
  // by similarity (PHYSICS.md) the field at sigma_t is (sigma_t / 2)^3 times
  // that at 2 at positions scaled by 2 / sigma_t, which checks the lookup's
  // frame, interpolation and scaling from sigma_t = 0.5 to 10.
  const double albedo = 0.9, g = 0.5, mc_sigma = 2;
  const Vec3 p(0.3, -0.2, 0.1), d = Normalize(Vec3(1, 2, 2));
  const Frame frame(d);
  const std::vector<std::pair<Vec3, Vec3>> optical_probes{
      {Vec3(0.8, 0.3, 1.0), Normalize(Vec3(0, 0, 1))},
      {Vec3(-1.2, 0.5, -0.6), Normalize(Vec3(1, 1, 0))},
      {Vec3(0.4, -1.5, 2.0), Normalize(Vec3(0, -1, 1))},
      {Vec3(2.2, 1.0, -1.4), Normalize(Vec3(-1, 0.3, -0.5))},
      {Vec3(0.7, 0.3, 3.0), Normalize(Vec3(0.2, 0.9, 0.1))}};
  for (SourceType source : {SourceType::kPoint, SourceType::kSegment}) {
    TableDefinition def;
    def.source = source;
    def.albedo = albedo;
    def.g = g;
    def.min_order = 3;
    def.photons = 1 << 18;
    def.grid.extent = 20;
    TableBuildStats stats;
    const MsTable table = BuildTable(def, &stats);
    // A finite segment of 1.5 mean free paths, besides the semi-infinite one.
    for (double optical_length :
         source == SourceType::kPoint ? std::vector<double>{kInf} : std::vector<double>{kInf, 1.5}) {
      std::vector<Probe> probes;
      for (const auto& [xo, wo] : optical_probes) probes.push_back({p + frame.ToWorld(xo) / mc_sigma, wo});
      EstimateByCollisions(source, albedo, g, 3, mc_sigma, p, d, optical_length / mc_sigma, 1 << 20,
                           0.35 / mc_sigma, probes);
      for (double sigma_t : {0.5, 2.0, 10.0}) {
        const double scale = std::pow(sigma_t / mc_sigma, 3);
        for (const Probe& probe : probes) {
          const Vec3 x = p + (probe.x - p) * (mc_sigma / sigma_t);
          const double length = optical_length / sigma_t;
          const double looked_up = optical_length == kInf
                                       ? table.Lookup(p, d, sigma_t, x, probe.w_o)
                                       : table.LookupSegment(p, d, length, sigma_t, x, probe.w_o);
          const double table_se = LookupError(table, stats, p, d, sigma_t, x);
          // 4 sigma, and 2% for averaging over the ball and the table's cells.
          EXPECT_NEAR(looked_up, scale * probe.mean,
                      4 * std::hypot(scale * probe.se, table_se) + 0.02 * scale * probe.mean)
              << (source == SourceType::kPoint ? "point" : "segment") << " sigma_t " << sigma_t
              << " optical length " << optical_length << " probe (" << x.x << "," << x.y << "," << x.z
              << "): independent " << scale * probe.mean << " +- " << scale * probe.se << ", table +- "
              << table_se;
        }
      }
    }
  }
}

TEST(MsTables, SameTableForAnyThreadCount) {
  // Photons go to a fixed number of blocks summed in block order.
  const TableDefinition def = SmallDefinition(SourceType::kSegment, 0.9, 0.4, 3, 1 << 12);
  std::vector<float> values[2];
  for (int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
    values[threads - 1] = BuildTable(def).values();
  }
  EXPECT_EQ(values[0], values[1]);
}

TEST(MsTables, CompressionStaysWithinItsStatedError) {
  // Encoded and decoded, the table differs from the original by exactly the
  // RMS error the encoder reports, and that is within the tolerance; random
  // lookups move by no more either.
  TableDefinition def;
  def.albedo = 0.95;
  def.g = 0.6;
  def.photons = 1 << 15;
  def.grid.extent = 10;
  TableBuildStats stats;
  const MsTable table = BuildTable(def, &stats);
  for (double tolerance : {0.003, 0.01, 0.05}) {
    const EncodedTable enc = EncodeTable(table, tolerance);
    const MsTable back = DecodeTable(def, enc.bytes);
    double err2 = 0, value2 = 0;
    for (size_t i = 0; i < table.values().size(); ++i) {
      const double d = double(back.values()[i]) - table.values()[i];
      err2 += d * d;
      value2 += double(table.values()[i]) * table.values()[i];
    }
    const double rms = std::sqrt(err2 / value2);
    EXPECT_NEAR(rms, enc.rms_relative_error, 1e-4 * enc.rms_relative_error + 1e-7);
    EXPECT_LE(enc.rms_relative_error, tolerance);
    EXPECT_LT(enc.bytes.size(), table.values().size() * sizeof(float));
    Rng rng(3, 0, 0);
    double lookup_err2 = 0, lookup2 = 0;
    for (int k = 0; k < 2000; ++k) {
      const double rho = 4 * rng.Uniform(), z = 8 * rng.Uniform() - 4;
      const double c = 2 * rng.Uniform() - 1, phi = kPi * rng.Uniform();
      const double a = table.Evaluate(rho, z, c, phi), b = back.Evaluate(rho, z, c, phi);
      lookup_err2 += (a - b) * (a - b);
      lookup2 += a * a;
    }
    EXPECT_LE(std::sqrt(lookup_err2 / lookup2), tolerance) << "tolerance " << tolerance;
  }
  // Noise is not worth keeping: with the statistical errors as a floor the
  // encoding only gets smaller.
  EXPECT_LE(EncodeTable(table, 0.01, &stats.cell_error).bytes.size(), EncodeTable(table, 0.01).bytes.size());
  EXPECT_THROW(DecodeTable(def, std::vector<uint8_t>(10, 0)), std::runtime_error);
}

TEST(MsTables, AzimuthApproximationIsWithinItsBound) {
  double worst = 0;
  for (int i = 0; i <= 2000; ++i)
    for (int j = 0; j <= 2000; ++j) {
      const double y = 3.0 * i / 2000, x = -3.0 + 6.0 * j / 2000;
      worst = std::max(worst, std::abs(AtanNonNegative(y, x) - std::atan2(y, x)));
    }
  EXPECT_LT(worst, 2e-5);
  EXPECT_EQ(AtanNonNegative(0, 0), 0);
}

// Along the source axis every azimuth is the same direction: the lookup
// must not depend on phi there (it did: the outermost cos bins were read at
// the asked phi, 55-70 % off along the axis at g = 0.7), and it stays
// continuous into the polar caps.
TEST(MsTables, LookupIsAzimuthIndependentAtThePoles) {
  TableDefinition def;
  def.source = SourceType::kSegment;
  def.albedo = 0.7;
  def.g = 0.7;
  def.grid.n_rho = 12;
  def.grid.n_z = 24;
  def.grid.n_cos = 8;
  def.grid.n_phi = 6;
  def.grid.extent = 6;
  def.photons = 1 << 15;
  const MsTable table = BuildTable(def);
  for (double rho : {0.3, 1.0, 2.5})
    for (double z : {-1.0, 0.4, 2.0})
      for (double pole : {-1.0, 1.0}) {
        const double at0 = table.Evaluate(rho, z, pole, 0.0);
        ASSERT_GT(at0, 0);
        for (double phi : {0.7, 1.9, kPi}) EXPECT_NEAR(table.Evaluate(rho, z, pole, phi), at0, 1e-6 * at0);
        // Inside the cap, halfway to the outermost centre, phi matters less
        // than at that centre.
        const double centre = pole * (1 - 1.0 / def.grid.n_cos), half = pole * (1 - 0.5 / def.grid.n_cos);
        const double spread_centre =
            std::abs(table.Evaluate(rho, z, centre, 0) - table.Evaluate(rho, z, centre, kPi));
        const double spread_half =
            std::abs(table.Evaluate(rho, z, half, 0) - table.Evaluate(rho, z, half, kPi));
        EXPECT_LE(spread_half, 0.5 * spread_centre + 1e-12 * at0);
      }
}

}  // namespace
}  // namespace haze::test
