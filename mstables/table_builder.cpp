#include "mstables/table_builder.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <string>

#include "engine/core/rng.h"
#include "engine/core/sampling.h"
#include "mstables/cell_averages.h"
#include "mstables/photon_rng.h"

namespace haze {

namespace {
constexpr int kBlocks = 8;  // fixed: the split does not follow the thread count
// Russian roulette at every event once the weight drops below this. At 1
// that is analog absorption (survival = albedo): at albedo 0.99, g = 0.7 it
// gave the same per-cell error as a 0.05 threshold from 3.5x fewer flights.
constexpr double kRouletteWeight = 1.0;
constexpr int64_t kProgressChunk = 4096;

struct Block {
  std::vector<double> hist;                     // per cell and direction bin: sum of factor * weight * length
  double inside = 0, outside = 0, dropped = 0;  // sums of weight * length (no factor)
};

class Tracer {
 public:
  explicit Tracer(const TableDefinition& def)
      : def_(def), grid_(def.grid), drop_radius2_(9 * def.grid.extent * def.grid.extent) {
    crossings_.reserve(size_t(2 * grid_.n_rho + grid_.n_z + 4));
    for (int i = 1; i < grid_.n_phi; ++i) cos_phi_edges_.push_back(std::cos(kPi * i / grid_.n_phi));
  }

  void Trace(int64_t photon, Block& block) {
    PhotonRng rng(Rng(def_.seed, def_.source == SourceType::kPoint ? 0 : 1, uint64_t(photon)).NextU64());
    Vec3 pos;
    double weight = 1;
    if (def_.source == SourceType::kSegment) {
      pos.z = -std::log(1 - rng.Uniform());  // the ray's first event, density exp(-s)
      weight = def_.albedo;
    }
    Vec3 w = SampleHenyeyGreenstein(Vec3(0, 0, 1), def_.g, {rng.Uniform(), rng.Uniform()});
    int events = 1;
    const int first_counted = def_.min_order - 1;  // an event on this flight would be order events + 1
    for (;;) {
      const double length = -std::log(1 - rng.Uniform());
      if (events >= first_counted) Deposit(pos, w, length, weight, block);
      pos += w * length;
      ++events;
      weight *= def_.albedo;
      if (LengthSquared(pos) > drop_radius2_) {
        // Expected remaining track: weight * albedo^j per later flight, mean length 1.
        const int skipped = std::max(0, first_counted - events);
        block.dropped += weight * std::pow(def_.albedo, skipped) / (1 - def_.albedo);
        return;
      }
      if (weight < kRouletteWeight) {
        if (rng.Uniform() * kRouletteWeight >= weight) return;
        weight = kRouletteWeight;
      }
      w = SampleHenyeyGreenstein(w, def_.g, {rng.Uniform(), rng.Uniform()});
    }
  }

 private:
  // Cuts the flight a + t w, t in [0, length], at every cell boundary it
  // crosses and deposits each piece at its midpoint's cell and direction bin.
  void Deposit(const Vec3& a, const Vec3& w, double length, double weight, Block& block) {
    const TableGrid& g = grid_;
    auto& ts = crossings_;
    ts.clear();
    ts.push_back(0);
    ts.push_back(length);
    // z boundaries (z is linear in t).
    if (w.z != 0) {
      const double z0 = a.z, z1 = a.z + w.z * length;
      const double lo = std::min(z0, z1), hi = std::max(z0, z1);
      const int e0 = std::max(0, int(std::ceil(g.ZCoord(lo))));
      const int e1 = std::min(g.n_z, int(std::floor(g.ZCoord(hi))));
      for (int e = e0; e <= e1; ++e) {
        const double t = (g.ZEdge(e) - a.z) / w.z;
        if (t > 0 && t < length) ts.push_back(t);
      }
    }
    // rho boundaries: rho^2 = A t^2 + B t + C falls until t*, then rises.
    const double A = w.x * w.x + w.y * w.y;
    if (A > 1e-14) {
      const double B = 2 * (a.x * w.x + a.y * w.y), C = a.x * a.x + a.y * a.y;
      const double t_min = std::clamp(-B / (2 * A), 0.0, length);
      auto rho_at = [&](double t) { return std::sqrt(std::max(0.0, (A * t + B) * t + C)); };
      const double r_start = rho_at(0), r_min = rho_at(t_min), r_end = rho_at(length);
      auto add_roots = [&](double r_hi, double sign) {
        const int e0 = std::max(1, int(std::ceil(g.RhoCoord(r_min))));
        const int e1 = std::min(g.n_rho, int(std::floor(g.RhoCoord(r_hi))));
        for (int e = e0; e <= e1; ++e) {
          const double R = g.RhoEdge(e);
          const double disc = B * B - 4 * A * (C - R * R);
          if (disc < 0) continue;
          const double t = (-B + sign * std::sqrt(disc)) / (2 * A);
          if (t > 0 && t < length) ts.push_back(t);
        }
      };
      if (t_min > 0) add_roots(r_start, -1.0);
      if (t_min < length) add_roots(r_end, +1.0);
    }
    // Few crossings per flight: insertion sort beats std::sort here.
    for (size_t i = 1; i < ts.size(); ++i)
      for (size_t j = i; j > 0 && ts[j] < ts[j - 1]; --j) std::swap(ts[j], ts[j - 1]);

    const double cos_theta = std::clamp(w.z, -1.0, 1.0);
    const int ic = std::min(g.n_cos - 1, int(g.CosCoord(cos_theta)));
    const double w_xy = std::sqrt(A);
    const size_t dirs = g.num_dirs();
    for (size_t k = 0; k + 1 < ts.size(); ++k) {
      const double dt = ts[k + 1] - ts[k];
      if (dt <= 0) continue;
      const Vec3 mid = a + w * (0.5 * (ts[k] + ts[k + 1]));
      const double rho = std::sqrt(mid.x * mid.x + mid.y * mid.y);
      const double amount = weight * dt;
      if (!g.Inside(rho, mid.z)) {
        block.outside += amount;
        continue;
      }
      block.inside += amount;
      // Azimuth of w about the axis, from the radial direction at mid: its
      // bin from cos(phi) against the bin edges' cosines (no atan2).
      int ip = 0;
      if (rho > 0 && w_xy > 0) {
        const double cos_phi = (mid.x * w.x + mid.y * w.y) / (rho * w_xy);
        while (ip + 1 < g.n_phi && cos_phi < cos_phi_edges_[size_t(ip)]) ++ip;
      }
      const size_t cell = size_t(g.RhoCell(rho)) * size_t(g.n_z) + size_t(g.ZCell(mid.z));
      block.hist[cell * dirs + size_t(ic) * size_t(g.n_phi) + size_t(ip)] +=
          amount * SingularFactor(def_.source, def_.min_order, rho, mid.z);
    }
  }

  const TableDefinition& def_;
  const TableGrid& grid_;
  const double drop_radius2_;
  std::vector<double> crossings_;
  std::vector<double> cos_phi_edges_;  // cos of the inner phi bin edges, decreasing
};

Vec3 DirectionInBin(const TableGrid& g, double cos_coord, double phi_coord, bool mirrored) {
  const double cos_theta = 2.0 * cos_coord / g.n_cos - 1.0;
  const double phi = kPi * phi_coord / g.n_phi * (mirrored ? -1.0 : 1.0);
  const double sin_theta = std::sqrt(std::max(0.0, 1 - cos_theta * cos_theta));
  return {sin_theta * std::cos(phi), sin_theta * std::sin(phi), cos_theta};
}

// Q[j][i]: the bin average over w_o in bin j of the integral of the phase
// function over bin i and its mirror image; each column is normalised to
// sum to one, the discrete form of "the phase function integrates to one",
// so the convolution conserves energy exactly.
std::vector<double> PhaseMatrix(const TableGrid& g, double hg_g) {
  const int dirs = int(g.num_dirs());
  constexpr int kSubOut = 3, kSubIn = 5;
  std::vector<Vec3> in_samples;  // per bin i: kSubIn^2 samples on each side
  std::vector<Vec3> out_samples;
  for (int ic = 0; ic < g.n_cos; ++ic)
    for (int ip = 0; ip < g.n_phi; ++ip) {
      for (int a = 0; a < kSubIn; ++a)
        for (int b = 0; b < kSubIn; ++b)
          for (bool m : {false, true})
            in_samples.push_back(DirectionInBin(g, ic + (a + 0.5) / kSubIn, ip + (b + 0.5) / kSubIn, m));
      for (int a = 0; a < kSubOut; ++a)
        for (int b = 0; b < kSubOut; ++b)
          out_samples.push_back(DirectionInBin(g, ic + (a + 0.5) / kSubOut, ip + (b + 0.5) / kSubOut, false));
    }
  const size_t per_in = size_t(2 * kSubIn * kSubIn), per_out = size_t(kSubOut * kSubOut);
  const double sample_solid_angle = g.HalfBinSolidAngle() / (kSubIn * kSubIn);
  std::vector<double> q(size_t(dirs) * size_t(dirs));
  tbb::parallel_for(0, dirs, [&](int j) {
    for (int i = 0; i < dirs; ++i) {
      double sum = 0;
      for (size_t o = 0; o < per_out; ++o)
        for (size_t s = 0; s < per_in; ++s)
          sum += HenyeyGreenstein(
              Dot(out_samples[size_t(j) * per_out + o], in_samples[size_t(i) * per_in + s]), hg_g);
      q[size_t(j) * size_t(dirs) + size_t(i)] = sum * sample_solid_angle / double(per_out);
    }
  });
  for (int i = 0; i < dirs; ++i) {
    double column = 0;
    for (int j = 0; j < dirs; ++j) column += q[size_t(j) * size_t(dirs) + size_t(i)];
    for (int j = 0; j < dirs; ++j) q[size_t(j) * size_t(dirs) + size_t(i)] /= column;
  }
  return q;
}
}  // namespace

void ValidateDefinition(const TableDefinition& def) {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("multiple-scattering table: " + what);
  };
  if (!(def.albedo > 0 && def.albedo < 1))
    fail("albedo must be in (0, 1), got " + std::to_string(def.albedo));
  if (!(std::abs(def.g) < 1)) fail("|g| must be < 1, got " + std::to_string(def.g));
  if (def.min_order < 2) fail("the handover order m must be >= 2, got " + std::to_string(def.min_order));
  if (!(def.grid.extent > 0 && std::isfinite(def.grid.extent)))
    fail("extent must be positive (mean free paths), got " + std::to_string(def.grid.extent));
  if (def.photons <= 0) fail("photon count must be positive");
  if (def.grid.n_rho < 2 || def.grid.n_z < 2 || def.grid.n_cos < 2 || def.grid.n_phi < 1)
    fail("grid too small");
}

MsTable BuildTable(const TableDefinition& def, TableBuildStats* stats, const TableProgress& progress) {
  ValidateDefinition(def);
  const auto start = std::chrono::steady_clock::now();
  const TableGrid& grid = def.grid;
  std::vector<Block> blocks(kBlocks);
  std::atomic<int64_t> done{0};
  std::mutex progress_mutex;
  tbb::parallel_for(0, kBlocks, 1, [&](int b) {
    Block& block = blocks[size_t(b)];
    block.hist.assign(grid.size(), 0.0);
    Tracer tracer(def);
    const int64_t begin = def.photons * b / kBlocks, end = def.photons * (b + 1) / kBlocks;
    int64_t unreported = 0;
    for (int64_t p = begin; p < end; ++p) {
      tracer.Trace(p, block);
      if (++unreported == kProgressChunk || p + 1 == end) {
        const int64_t now = done.fetch_add(unreported) + unreported;
        unreported = 0;
        if (progress) {
          std::lock_guard<std::mutex> lock(progress_mutex);
          progress(now, def.photons);
        }
      }
    }
  });

  // Radiance per cell and bin, per block (each block is 1/kBlocks of the
  // photons), then S = albedo * Q L.
  const std::vector<double> q = PhaseMatrix(grid, def.g);
  const size_t dirs = grid.num_dirs(), cells = grid.num_cells();
  std::vector<float> values(grid.size());
  std::vector<double> variance(cells, 0.0);
  const double per_block_photons = double(def.photons) / kBlocks;
  tbb::parallel_for(size_t(0), cells, [&](size_t cell) {
    const int ir = int(cell / size_t(grid.n_z)), iz = int(cell % size_t(grid.n_z));
    const double norm =
        def.albedo / (per_block_photons * grid.CellVolume(ir, iz) * 2 * grid.HalfBinSolidAngle());
    // Per bin: the mean over blocks and the variance of that mean; bins
    // are independent estimates, so Var(S_j) = sum_i Q_ji^2 Var(L_i).
    std::vector<double> l_mean(dirs), l_var(dirs), s_mean(dirs, 0.0), s_var(dirs, 0.0);
    for (size_t i = 0; i < dirs; ++i) {
      double sum = 0, sum2 = 0;
      for (int b = 0; b < kBlocks; ++b) {
        const double x = blocks[size_t(b)].hist[cell * dirs + i] * norm;
        sum += x;
        sum2 += x * x;
      }
      l_mean[i] = sum / kBlocks;
      l_var[i] = std::max(0.0, sum2 / kBlocks - l_mean[i] * l_mean[i]) / (kBlocks - 1);
    }
    for (size_t i = 0; i < dirs; ++i) {
      if (l_mean[i] == 0 && l_var[i] == 0) continue;
      const double li = l_mean[i], vi = l_var[i];
      for (size_t j = 0; j < dirs; ++j) {
        const double qji = q[j * dirs + i];
        s_mean[j] += qji * li;
        s_var[j] += qji * qji * vi;
      }
    }
    for (size_t j = 0; j < dirs; ++j) {
      values[cell * dirs + j] = float(s_mean[j]);
      variance[cell] += s_var[j];
    }
  });

  // Lookups interpolate between cell centres: store node values whose
  // interpolant keeps every cell's tallied integral (cell_averages.h).
  CellAveragesToNodes(grid, values);

  if (stats) {
    TableBuildStats st;
    // The errors reported are the node values', not the averages'.
    PropagateCellVariances(grid, variance);
    double var_sum = 0, energy_sum = 0;
    for (size_t c = 0; c < cells; ++c) var_sum += variance[c];
    for (const float v : values) energy_sum += double(v) * double(v);
    double block_sum = 0, block_sum2 = 0;
    for (const Block& b : blocks) {
      st.inside_integral += b.inside;
      st.outside_integral += b.outside;
      st.dropped_integral += b.dropped;
      const double total = (b.inside + b.outside + b.dropped) * kBlocks;  // block b's estimate, unscaled
      block_sum += total;
      block_sum2 += total * total;
    }
    const double block_mean = block_sum / kBlocks;
    st.total_se = std::sqrt(std::max(0.0, block_sum2 / kBlocks - block_mean * block_mean) / (kBlocks - 1));
    // Integrals of S = albedo * track length per photon.
    const double scale = def.albedo / double(def.photons);
    st.inside_integral *= scale;
    st.outside_integral *= scale;
    st.dropped_integral *= scale;
    st.total_se *= scale;
    st.relative_error = energy_sum > 0 ? std::sqrt(var_sum / energy_sum) : 0;
    st.cell_error.resize(cells);
    for (size_t c = 0; c < cells; ++c) st.cell_error[c] = float(std::sqrt(variance[c] / double(dirs)));
    st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    *stats = st;
  }
  return MsTable(def, std::move(values));
}

}  // namespace haze
