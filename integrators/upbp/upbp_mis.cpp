#include "integrators/upbp/upbp_mis.h"

#include <cmath>

namespace haze::upbp {

namespace {
double Remap(double pdf) { return pdf != 0 ? pdf : 1.0; }

double Heuristic(double x, double exponent) {
  if (exponent == 2) return x * x;
  if (exponent == 1) return x;
  if (exponent == 0) return 1;
  return std::pow(x, exponent);
}

bool BptValid(const MisVertex* path, int n, int s, const MisSettings& settings) {
  if (!(settings.estimators & kBpt) || s < 0 || s > n - 1) return false;
  if (s == 0) return !path[0].delta_light;  // the camera path may reach it through specular vertices
  return !path[s - 1].specular && !path[s].specular;
}

bool MergeValid(const MisVertex* path, int n, Estimator e, int i, const MisSettings& settings) {
  if (!(settings.estimators & e) || i < 1 || i > n - 2 || path[i].specular) return false;
  return e == kSurf ? !path[i].medium : path[i].medium;
}

// The merge's factor over BPT(i + 1), with delta densities remapped.
double MergeFactor(const MisVertex& v, Estimator e, const MisSettings& settings) {
  switch (e) {
    case kSurf:
      return Remap(v.pc) * settings.surf_factor;
    case kPp3d:
      return Remap(v.pc) * settings.pp3d_factor;
    case kPb2d:
      return Remap(v.pc) * v.c_beam * settings.pb2d_factor;
    case kBb1d:
      return v.l_beam * Remap(v.pc) * v.c_beam * v.sin_theta * settings.bb1d_factor;
    case kBpt:
      break;
  }
  return 0;
}

constexpr Estimator kMerges[] = {kSurf, kPp3d, kPb2d, kBb1d};
}  // namespace

int EstimatorIndex(Estimator e) {
  switch (e) {
    case kBpt:
      return 0;
    case kSurf:
      return 1;
    case kPp3d:
      return 2;
    case kPb2d:
      return 3;
    case kBb1d:
      return 4;
  }
  return 0;
}

const char* EstimatorName(Estimator e) {
  static const char* const kNames[] = {"bpt", "surf", "pp3d", "pb2d", "bb1d"};
  return kNames[EstimatorIndex(e)];
}

bool TechniqueValid(const MisVertex* path, int n, Technique t, const MisSettings& settings) {
  return t.estimator == kBpt ? BptValid(path, n, t.index, settings)
                             : MergeValid(path, n, t.estimator, t.index, settings);
}

double TechniqueDensity(const MisVertex* path, int n, Technique t, const MisSettings& settings) {
  const int s = t.estimator == kBpt ? t.index : t.index + 1;
  double p = 1;
  for (int j = 0; j < n; ++j) p *= j < s ? path[j].pl : path[j].pc;
  if (t.estimator == kBpt) return s == n - 1 ? p * settings.light_tracing_count : p;
  const MisVertex& v = path[t.index];
  switch (t.estimator) {
    case kSurf:
      return p * v.pc * settings.surf_factor;
    case kPp3d:
      return p * v.pc * settings.pp3d_factor;
    case kPb2d:
      return p * v.pc * v.c_beam * settings.pb2d_factor;
    case kBb1d:
      return p * v.l_beam * v.pc * v.c_beam * v.sin_theta * settings.bb1d_factor;
    case kBpt:
      break;
  }
  return 0;
}

double MisWeight(const MisVertex* path, int n, Technique t, const MisSettings& settings) {
  if (!TechniqueValid(path, n, t, settings)) return 0;
  const double beta = settings.exponent;
  const int s_ref = t.estimator == kBpt ? t.index : t.index + 1;
  auto bpt_count = [&](int s) { return s == n - 1 ? settings.light_tracing_count : 1.0; };
  const double own =
      t.estimator == kBpt ? bpt_count(s_ref) : MergeFactor(path[t.index], t.estimator, settings);

  // rho_s = BPT(s) / BPT(s_ref), walked outward from s_ref; each split s
  // also carries the merges at vertex s - 1 (whose density is BPT(s) times a factor).
  double sum = 0;
  auto add_split = [&](int s, double rho) {
    if (BptValid(path, n, s, settings)) sum += Heuristic(rho * bpt_count(s), beta);
    const int i = s - 1;
    for (Estimator e : kMerges)
      if (MergeValid(path, n, e, i, settings))
        sum += Heuristic(rho * MergeFactor(path[i], e, settings), beta);
  };
  add_split(s_ref, 1.0);
  double rho = 1;
  for (int s = s_ref - 1; s >= 0; --s) {
    rho *= Remap(path[s].pc) / Remap(path[s].pl);
    add_split(s, rho);
  }
  rho = 1;
  for (int s = s_ref + 1; s <= n - 1; ++s) {
    rho *= Remap(path[s - 1].pl) / Remap(path[s - 1].pc);
    add_split(s, rho);
  }
  // Deep in a dense medium the densities and beam ratios leave double's
  // range (a long query beam's 1 / event density at exp(-700)): inf / inf.
  // Such a path carries a transmittance of the same order, so dropping it
  // loses nothing measurable, where a NaN would discard the whole sample.
  const double w = sum > 0 ? Heuristic(own, beta) / sum : 0;
  return std::isfinite(w) ? w : 0;
}

}  // namespace haze::upbp
