#include "mstables/halfspace_gain.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include "engine/core/rng.h"
#include "engine/core/sampling.h"
#include "engine/scene/materials.h"
#include "mstables/photon_rng.h"

namespace haze {

double HalfspaceImageDistance(double albedo, double g) { return 2 / (3 * (1 - albedo * g)); }

double DiffuseFresnelReflectance(double eta) {
  if (eta >= 1) return -1.440 / (eta * eta) + 0.710 / eta + 0.668 + 0.0636 * eta;
  return -0.4399 + 0.7099 / eta - 0.3319 / (eta * eta) + 0.0636 / (eta * eta * eta);
}

namespace {
constexpr int kBlocks = 8;  // fixed: the split does not follow the thread count

struct Tally {
  // [depth][mu of the flight]: weight * track length. `reflecting`: the
  // half-space with the Fresnel boundary; `unbounded` and `mirrored`: the
  // same walks in an unbounded medium, at depth z and at the image point
  // -2 z_b - z with the direction mirrored, whose difference is the image
  // rule's field.
  std::vector<double> reflecting, unbounded, mirrored;
};

class HalfspaceTracer {
 public:
  HalfspaceTracer(const HalfspaceGainDefinition& def, double z_b) : def_(def), z_b_(z_b) {}

  /// Both walks of one photon, drawing the same random numbers, so they
  /// coincide until the first boundary crossing (correlated: the ratio's
  /// noise is that of what the boundary changes).
  void Trace(int64_t photon, Tally& tally) const {
    Walk(photon, /*bounded=*/true, tally);
    Walk(photon, /*bounded=*/false, tally);
  }

  double DepthEdge(int i) const {
    const double u = double(i) / def_.n_depth;
    return def_.extent * u * u;
  }

 private:
  void Walk(int64_t photon, bool bounded, Tally& tally) const {
    PhotonRng rng(Rng(def_.seed, 2, uint64_t(photon)).NextU64());
    double z = -std::log(1 - rng.Uniform());  // the entering ray's first event
    Vec3 w = SampleHenyeyGreenstein(Vec3(0, 0, 1), def_.g, {rng.Uniform(), rng.Uniform()});
    double weight = def_.albedo;
    int events = 1;
    const int first_counted = def_.min_order - 1;
    const double drop = 3 * def_.extent;
    for (;;) {
      const double length = -std::log(1 - rng.Uniform());
      const bool counted = events >= first_counted;
      const double z_end = z + w.z * length;
      if (!bounded) {
        if (counted) {
          Deposit(z, z_end, w.z, weight, tally.unbounded);
          Deposit(-2 * z_b_ - z, -2 * z_b_ - z_end, -w.z, weight, tally.mirrored);
        }
        z = z_end;
        if (std::abs(z + z_b_) > drop + z_b_) return;
      } else if (w.z < 0 && z_end < 0) {  // reaches the boundary
        const double t_hit = -z / w.z;
        if (counted) Deposit(z, 0, w.z, weight, tally.reflecting);
        weight *= FresnelDielectric(w.z, def_.eta);  // from inside: cos_i < 0 against the outward normal
        if (weight <= 0) return;
        // The rest of this flight is not tallied (unless def_.reflected): light whose last
        // interaction before the camera-side event is the reflection is the
        // integrators' surface branch (vrl: an HG ray to the surface, then
        // path tracing), which renders it exactly. The gain counts what
        // reflection adds to the volume-to-volume field only.
        w.z = -w.z;
        z = w.z * (length - t_hit);
        if (counted && def_.reflected) Deposit(0, z, w.z, weight, tally.reflecting);
      } else {
        if (counted) Deposit(z, z_end, w.z, weight, tally.reflecting);
        z = z_end;
        if (z > drop) return;
      }
      ++events;
      weight *= def_.albedo;
      if (weight < 1) {  // analog absorption, as the table builder
        if (rng.Uniform() >= weight) return;
        weight = 1;
      }
      w = SampleHenyeyGreenstein(w, def_.g, {rng.Uniform(), rng.Uniform()});
    }
  }

  // The flight from depth z0 to z1 with direction cosine mu, cut at the
  // depth cells in [0, extent]; track length per cell is the depth step
  // over |mu|.
  void Deposit(double z0, double z1, double mu, double weight, std::vector<double>& cells) const {
    const int n = def_.n_depth;
    const int im = std::clamp(int((mu + 1) * 0.5 * def_.n_mu), 0, def_.n_mu - 1);
    const double lo = std::max(0.0, std::min(z0, z1)), hi = std::min(def_.extent, std::max(z0, z1));
    if (!(hi > lo)) return;  // outside the tallied depths, or parallel to the boundary (measure zero)
    const double inv_mu = 1 / std::abs(mu);
    int i = std::min(n - 1, int(std::sqrt(lo / def_.extent) * n));
    double z = lo;
    while (z < hi && i < n) {
      const double edge = std::min(hi, DepthEdge(i + 1));
      cells[size_t(i) * size_t(def_.n_mu) + size_t(im)] += weight * (edge - z) * inv_mu;
      z = edge;
      ++i;
    }
  }

  const HalfspaceGainDefinition& def_;
  const double z_b_;
};

// M[k][j]: the HG phase averaged over azimuth between w_o in mu bin k and
// flight directions in mu bin j (the field is symmetric about the normal).
std::vector<double> AzimuthalPhase(int n_mu, double g) {
  constexpr int kSubOut = 3, kSubIn = 5, kPhi = 32;
  std::vector<double> m(size_t(n_mu) * size_t(n_mu));
  for (int k = 0; k < n_mu; ++k)
    for (int j = 0; j < n_mu; ++j) {
      double sum = 0;
      for (int a = 0; a < kSubOut; ++a) {
        const double mo = -1 + 2 * (k + (a + 0.5) / kSubOut) / n_mu;
        for (int b = 0; b < kSubIn; ++b) {
          const double mi = -1 + 2 * (j + (b + 0.5) / kSubIn) / n_mu;
          const double s = std::sqrt(std::max(0.0, (1 - mo * mo) * (1 - mi * mi)));
          for (int c = 0; c < kPhi; ++c)
            sum += HenyeyGreenstein(mo * mi + s * std::cos(kPi * (c + 0.5) / kPhi), g);
        }
      }
      m[size_t(k) * size_t(n_mu) + size_t(j)] = sum / (kSubOut * kSubIn * kPhi);
    }
  return m;
}
}  // namespace

namespace {
void ValidateGainDefinition(const HalfspaceGainDefinition& def) {
  if (!(def.albedo > 0 && def.albedo < 1))
    throw std::invalid_argument("halfspace gain: albedo must be in (0, 1)");
  if (!(std::abs(def.g) < 1)) throw std::invalid_argument("halfspace gain: |g| must be < 1");
  if (def.min_order < 2) throw std::invalid_argument("halfspace gain: m must be >= 2");
  if (!(def.eta > 0)) throw std::invalid_argument("halfspace gain: eta must be > 0");
  if (!(def.extent > 0) || def.n_depth < 1 || def.n_mu < 1 || def.photons < kBlocks)
    throw std::invalid_argument("halfspace gain: extent, grid and photons must be positive");
}
}  // namespace

HalfspaceGain::HalfspaceGain(const HalfspaceGainDefinition& def, std::vector<float> gain,
                             double relative_error, double seconds)
    : def_(def), gain_(std::move(gain)), relative_error_(relative_error), seconds_(seconds) {
  ValidateGainDefinition(def);
  if (gain_.size() != size_t(def.n_depth) * size_t(def.n_mu))
    throw std::invalid_argument("halfspace gain: " + std::to_string(gain_.size()) + " values for a " +
                                std::to_string(def.n_depth) + " x " + std::to_string(def.n_mu) + " grid");
  for (const float v : gain_)
    if (!(std::isfinite(v) && v > 0))
      throw std::invalid_argument("halfspace gain: value " + std::to_string(v) +
                                  " is not finite and positive");
}

HalfspaceGain::HalfspaceGain(const HalfspaceGainDefinition& def) : def_(def) {
  ValidateGainDefinition(def);
  const auto start = std::chrono::steady_clock::now();
  const size_t cells = size_t(def.n_depth) * size_t(def.n_mu);
  std::vector<Tally> blocks(kBlocks);
  HalfspaceTracer tracer(def_, HalfspaceImageDistance(def.albedo, def.g));
  tbb::parallel_for(0, kBlocks, 1, [&](int b) {
    Tally& t = blocks[size_t(b)];
    t.reflecting.assign(cells, 0);
    t.unbounded.assign(cells, 0);
    t.mirrored.assign(cells, 0);
    const int64_t begin = def.photons * b / kBlocks, end = def.photons * (b + 1) / kBlocks;
    for (int64_t p = begin; p < end; ++p) tracer.Trace(p, t);
  });
  const std::vector<double> phase = AzimuthalPhase(def.n_mu, def.g);
  // S = phase * L per depth cell: the traced field and the image rule's.
  auto source = [&](const std::vector<double>& l, size_t depth, int k) {
    double s = 0;
    for (int j = 0; j < def.n_mu; ++j)
      s += phase[size_t(k) * size_t(def.n_mu) + size_t(j)] * l[depth * size_t(def.n_mu) + size_t(j)];
    return s;
  };
  auto model = [&](const Tally& t, size_t depth, int k) {
    return source(t.unbounded, depth, k) - source(t.mirrored, depth, k);
  };
  Tally total;
  total.reflecting.assign(cells, 0);
  total.unbounded.assign(cells, 0);
  total.mirrored.assign(cells, 0);
  for (const Tally& t : blocks)
    for (size_t i = 0; i < cells; ++i) {
      total.reflecting[i] += t.reflecting[i];
      total.unbounded[i] += t.unbounded[i];
      total.mirrored[i] += t.mirrored[i];
    }
  gain_.assign(cells, 1.0f);
  double err2 = 0, weights = 0;
  for (size_t d = 0; d < size_t(def.n_depth); ++d)
    for (int k = 0; k < def.n_mu; ++k) {
      const double image = model(total, d, k);
      const double traced = source(total.reflecting, d, k);
      if (!(image > 0) || !(traced > 0)) continue;  // no photons here: leave the image rule alone
      const double gain = traced / image;
      gain_[d * size_t(def.n_mu) + size_t(k)] = float(gain);
      // Spread of the per-block ratios (each block is 1/8 of the photons).
      double sum = 0, sum2 = 0;
      int n = 0;
      for (const Tally& t : blocks) {
        const double o = model(t, d, k);
        if (!(o > 0)) continue;
        const double r = source(t.reflecting, d, k) / o;
        sum += r;
        sum2 += r * r;
        ++n;
      }
      if (n > 1) {  // weighted by the field, so that empty deep cells do not dominate
        const double mean = sum / n;
        const double var = std::max(0.0, (sum2 / n - mean * mean) * n / (n - 1)) / n;
        err2 += traced * var / (gain * gain);
        weights += traced;
      }
    }
  relative_error_ = weights > 0 ? std::sqrt(err2 / weights) : 0;
  seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

double HalfspaceGain::Evaluate(double depth, double mu_inward) const {
  if (gain_.empty()) return 1;
  const int nd = def_.n_depth, nm = def_.n_mu;
  const double fd = std::sqrt(std::max(0.0, depth) / def_.extent) * nd - 0.5;
  const double fm = (std::clamp(mu_inward, -1.0, 1.0) + 1) * 0.5 * nm - 0.5;
  auto axis = [](double f, int n, int* i0, int* i1, double* t) {
    *i0 = std::clamp(int(std::floor(f)), 0, n - 1);
    *i1 = std::min(*i0 + 1, n - 1);
    *t = std::clamp(f - *i0, 0.0, 1.0);
    if (f < 0) *t = 0;
  };
  int d0, d1, m0, m1;
  double td, tm;
  axis(fd, nd, &d0, &d1, &td);
  axis(fm, nm, &m0, &m1, &tm);
  auto at = [&](int d, int m) { return double(gain_[size_t(d) * size_t(nm) + size_t(m)]); };
  return (1 - td) * ((1 - tm) * at(d0, m0) + tm * at(d0, m1)) +
         td * ((1 - tm) * at(d1, m0) + tm * at(d1, m1));
}

}  // namespace haze
