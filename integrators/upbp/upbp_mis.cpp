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

// BPT(s) with x_{s-1} = before (null for s = 0) and x_s = at, s in range.
bool BptValidAt(const MisVertex* before, const MisVertex& at, const MisSettings& settings) {
  if (!(settings.estimators & kBpt)) return false;
  if (!before) return !at.delta_light;  // the camera path may reach it through specular vertices
  return !before->specular && !at.specular;
}

// Estimator e merging at v, an interior vertex (1 <= i <= n - 2).
bool MergeValidAt(const MisVertex& v, Estimator e, const MisSettings& settings) {
  if (!(settings.estimators & e) || v.specular) return false;
  return e == kSurf ? !v.medium : v.medium;
}

bool BptValid(const MisVertex* path, int n, int s, const MisSettings& settings) {
  return s >= 0 && s <= n - 1 && BptValidAt(s > 0 ? &path[s - 1] : nullptr, path[s], settings);
}

bool MergeValid(const MisVertex* path, int n, Estimator e, int i, const MisSettings& settings) {
  return i >= 1 && i <= n - 2 && MergeValidAt(path[i], e, settings);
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

namespace {
// T(s) of MisPrefix: the techniques of split s relative to BPT(s) (before:
// x_{s-1}, null for s = 0; at: x_s), each through the heuristic.
// merges_in_range: 1 <= s - 1 <= n - 2.
double SplitTerm(const MisVertex* before, const MisVertex& at, bool last, bool merges_in_range,
                 const MisSettings& settings) {
  const double beta = settings.exponent;
  double term = 0;
  if (BptValidAt(before, at, settings)) term += Heuristic(last ? settings.light_tracing_count : 1.0, beta);
  if (!merges_in_range) return term;
  for (Estimator e : kMerges)
    if (MergeValidAt(*before, e, settings)) term += Heuristic(MergeFactor(*before, e, settings), beta);
  return term;
}

double SplitTerm(const MisVertex* path, int n, int s, const MisSettings& settings) {
  return SplitTerm(s > 0 ? &path[s - 1] : nullptr, path[s], s == n - 1, s - 1 >= 1 && s - 1 <= n - 2,
                   settings);
}
}  // namespace

void LightPrefixSums(const MisVertex* light, int n, const MisSettings& settings, double* out) {
  // Splits inside the subpath: never the last of a full path (count 1), merges in range from x_1 on.
  double sum = 0;
  for (int k = 0; k < n; ++k) {
    if (k > 0) sum *= Heuristic(Remap(light[k - 1].pc) / Remap(light[k - 1].pl), settings.exponent);
    sum += SplitTerm(k > 0 ? &light[k - 1] : nullptr, light[k], false, k - 1 >= 1, settings);
    out[k] = sum;
  }
}

void CameraPrefixSums(const MisVertex* camera, int n, const MisSettings& settings, double* out) {
  // Split n - t of a full path: x_{s-1} is camera[t], x_s camera[t - 1]; t = 1 is light tracing.
  double sum = 0;
  for (int t = 1; t < n; ++t) {
    if (t > 1) sum *= Heuristic(Remap(camera[t - 1].pl) / Remap(camera[t - 1].pc), settings.exponent);
    sum += SplitTerm(&camera[t], camera[t - 1], t == 1, true, settings);
    out[t - 1] = sum;
  }
}

double MisWeight(const MisVertex* path, int n, Technique t, const MisSettings& settings,
                 const MisPrefix& prefix) {
  if (!TechniqueValid(path, n, t, settings)) return 0;
  const double beta = settings.exponent;
  const int s_ref = t.estimator == kBpt ? t.index : t.index + 1;
  const double own = t.estimator == kBpt ? (s_ref == n - 1 ? settings.light_tracing_count : 1.0)
                                         : MergeFactor(path[t.index], t.estimator, settings);

  // rho_s = BPT(s) / BPT(s_ref), walked outward from s_ref; each split s
  // carries T(s), BPT(s) and the merges at x_{s-1} (whose density is BPT(s)
  // times a factor). The walks stop where a prefix sum takes over.
  double sum = SplitTerm(path, n, s_ref, settings);
  double rho = 1;
  for (int s = s_ref - 1; s >= 0; --s) {
    rho *= Remap(path[s].pc) / Remap(path[s].pl);
    if (s == prefix.light_cut) {
      sum += Heuristic(rho, beta) * prefix.light_sum;
      break;
    }
    sum += Heuristic(rho, beta) * SplitTerm(path, n, s, settings);
  }
  const int camera_split = prefix.camera_cut > 0 ? n - prefix.camera_cut : -1;
  rho = 1;
  for (int s = s_ref + 1; s <= n - 1; ++s) {
    rho *= Remap(path[s - 1].pl) / Remap(path[s - 1].pc);
    if (s == camera_split) {
      sum += Heuristic(rho, beta) * prefix.camera_sum;
      break;
    }
    sum += Heuristic(rho, beta) * SplitTerm(path, n, s, settings);
  }
  // Deep in a dense medium the densities and beam ratios leave double's
  // range (a long query beam's 1 / event density at exp(-700)): inf / inf.
  // Such a path carries a transmittance of the same order, so dropping it
  // loses nothing measurable, where a NaN would discard the whole sample.
  const double w = sum > 0 ? Heuristic(own, beta) / sum : 0;
  return std::isfinite(w) ? w : 0;
}

}  // namespace haze::upbp
