// The extended multiple importance sampling of UPBP (Krivanek et al. 2014,
// sec. 5): one weight over techniques of different dimension that sample
// the same full path x_0 (light) ... x_{n-1} (camera).
//
// Every technique's extended density is a product of per-vertex densities
// (MisVertex) and, for merging techniques, a factor for the merged vertex
// x_i (N: light paths merged with; r: the estimator's radius):
//   BPT(s)   s light vertices, n - s camera vertices:  prod_{j<s} pl_j prod_{j>=s} pc_j
//            (t = 1, light tracing: times the light paths per camera path)
//   SURF(i)  BPT(i+1) * pc_i * N pi r^2                 surface photon mapping
//   PP3D(i)  BPT(i+1) * pc_i * N 4/3 pi r^3             photon points x query points
//   PB2D(i)  BPT(i+1) * pc_i^beam * N pi r^2            photon points x query beams
//   BB1D(i)  BPT(i+1) / pl_i * pl_i^beam * pc_i^beam * sin(theta_i) * N 2 r
//                                                       photon beams x query beams
// where the beam densities leave out the distance sampling at x_i (long
// beams) or replace it by the pass probability (short beams), and theta_i
// is the angle between the two beams (the 1D kernel's Jacobian: two lines
// fix a point and their separation with density p_l^beam p_c^beam sin theta).
// The weight is the power (or balance) heuristic over all valid techniques
// of the enabled estimators. Delta densities (next to specular vertices)
// cancel as in Veach's ratio walk: a zero density counts as 1 and no
// technique connects or merges at a specular vertex.
#pragma once

#include <cstdint>

namespace haze::upbp {

enum Estimator : unsigned { kBpt = 1, kSurf = 2, kPp3d = 4, kPb2d = 8, kBb1d = 16 };
inline constexpr int kNumEstimators = 5;
/// Index 0..4 of a single estimator bit (the debug layers' order).
int EstimatorIndex(Estimator e);
const char* EstimatorName(Estimator e);

struct MisVertex {
  double pl = 0, pc = 0;  // density of this vertex from the light side / the camera side (0: delta)
  // Medium vertices: beam density / density from either side (a ratio of flight factors).
  double l_beam = 0, c_beam = 0;
  double sin_theta = 0;      // medium vertices: between the light-side and camera-side directions
  bool medium = false;       // a medium vertex (else surface, light or camera)
  bool specular = false;     // a delta surface: no connection or merge there
  bool delta_light = false;  // x_0 only: a point or spot light (no camera path reaches it)
};

struct MisSettings {
  unsigned estimators = kBpt;
  double exponent = 2;             // 2: power heuristic, 1: balance, 0: equal weights over valid techniques
  double light_tracing_count = 1;  // light paths per camera path (BPT's t = 1 technique)
  // N pi r^2, N 4/3 pi r^3, N pi r^2, N 2 r of the merging estimators.
  double surf_factor = 0, pp3d_factor = 0, pb2d_factor = 0, bb1d_factor = 0;
};

struct Technique {
  Estimator estimator = kBpt;
  int index = 0;  // BPT: s, the light vertices; merges: i, the merged vertex
};

/// Whether technique t can sample the path of n vertices (with the enabled estimators).
bool TechniqueValid(const MisVertex* path, int n, Technique t, const MisSettings& settings);
/// The technique's extended density, as the plain product above (for tests;
/// MisWeight uses ratios).
double TechniqueDensity(const MisVertex* path, int n, Technique t, const MisSettings& settings);
/// The denominator's terms of the splits deep inside one subpath, summed
/// once per subpath instead of once per estimate (the recursion of VCM,
/// Georgiev et al. 2012, sec. 4, applied to the sum above): with
/// T(s) = [BPT(s) valid] H(BPT(s)'s count) + sum of H(factor) over the merges
/// valid at x_{s-1}, and H the heuristic (multiplicative: H(ab) = H(a) H(b)),
///   light side  L_0 = T(0),      L_k = H(pc_{k-1} / pl_{k-1}) L_{k-1} + T(k)
///   camera side C_1 = T(n - 1),  C_t = H(pl_{n-t} / pc_{n-t}) C_{t-1} + T(n - t)
/// (delta densities remapped to 1), so that sum_{s<=k} H(BPT(s)) T(s) =
/// H(BPT(k)) L_k and sum_{s>=n-t} H(BPT(s)) T(s) = H(BPT(n-t)) C_t. A sum
/// stands for its splits only where every density it reads is the
/// estimate's: up to two vertices before an estimate's connection or merge
/// on either side, so L at its light side's third-last vertex and C at
/// its camera side's (MisPrefix).
struct MisPrefix {
  int light_cut = -1;     // k (< the technique's s): splits s <= k are light_sum (-1: none)
  double light_sum = 0;   // L_k
  int camera_cut = 0;     // t: splits s >= n - t (> the technique's s) are camera_sum (0: none)
  double camera_sum = 0;  // C_t
};
/// L_k for k = 0..n-1 of a light subpath's MIS vertices (light[0] on the
/// light; pl its own densities). Entries whose pc the subpath has not fixed
/// (its last two) are computed from whatever it holds: no estimate reads them.
void LightPrefixSums(const MisVertex* light, int n, const MisSettings& settings, double* out);
/// C_t for t = 1..n-1 (out[t - 1]) of a camera subpath's MIS vertices in
/// the camera's order (camera[0] the camera; pl the light side's densities),
/// for full paths in which camera[t] is not the light vertex x_0.
void CameraPrefixSums(const MisVertex* camera, int n, const MisSettings& settings, double* out);

/// The MIS weight of technique t for the path (0 if t is not valid). With a
/// prefix, path entries before its light cut and from n - camera cut on are
/// not read.
double MisWeight(const MisVertex* path, int n, Technique t, const MisSettings& settings,
                 const MisPrefix& prefix = {});

}  // namespace haze::upbp
