// Path pieces shared by every integrator: chromatic free-flight sampling and
// transmittance of shadow rays through index-matched boundaries.
#pragma once

#include "engine/core/rng.h"
#include "engine/scene/medium_stack.h"
#include "engine/scene/scene.h"

namespace haze {

/// Outcome of a free flight through a homogeneous medium up to distance tmax.
struct FreeFlight {
  bool scattered = false;  // a volume event at distance t < tmax
  double t = 0;
  RGB weight;         // throughput factor: Tr sigma_s / pdf at an event, Tr / P(pass) otherwise
  RGB transmittance;  // Tr over the flight, to t
};

/// Samples a free-flight distance for a chromatic medium by one-sample MIS
/// over the colour channels (balance heuristic; the "average pdf" of
/// Wilkie et al. 2014 applied per flight): pick a channel uniformly, sample
/// its exponential, and divide by the mixture density of all three. This is
/// unbiased for every channel whichever one generated the distance.
inline FreeFlight SampleFreeFlight(const Medium& m, double tmax, Rng& rng) {
  FreeFlight f;
  const bool gray = m.sigma_t.IsGray();
  const int channel = gray ? 0 : int(rng.UniformInt(3));
  const double u = rng.Uniform();
  const double sigma = m.sigma_t[channel];
  const double t = sigma > 0 ? -std::log1p(-u) / sigma : kInf;
  if (t < tmax) {
    const RGB tr = m.Transmittance(t);
    const double pdf = gray ? m.sigma_t.r * tr.r : (m.sigma_t * tr).Average();
    f.scattered = true;
    f.t = t;
    f.weight = tr * m.sigma_s / pdf;
    f.transmittance = tr;
  } else {
    const RGB tr = m.Transmittance(tmax);
    const double p_pass = gray ? tr.r : tr.Average();
    f.t = tmax;
    f.weight = p_pass > 0 ? tr / p_pass : RGB(0);
    f.transmittance = tr;
  }
  return f;
}

/// The density with which SampleFreeFlight produces its outcome over a
/// flight whose transmittance is tr: an event at its end (per unit length)
/// or passing beyond it (a probability). Bidirectional MIS needs it for both
/// directions of a segment.
inline double FreeFlightDensity(const Medium& m, const RGB& tr, bool scattered) {
  if (m.sigma_t.IsGray()) return scattered ? m.sigma_t.r * tr.r : tr.r;
  return scattered ? (m.sigma_t * tr).Average() : tr.Average();
}

/// Transmittance from `origin` (in the medium given by `stack`) along unit
/// `dir` over `distance` (may be infinite): index-matched boundaries are
/// crossed, any other surface blocks. Returns black when blocked.
/// `on_piece(medium, transmittance)` sees every medium piece crossed, in
/// order (bidirectional MIS needs their free-flight densities).
template <typename OnPiece>
RGB ShadowTransmittance(const Scene& scene, Vec3 origin, const Vec3& dir, double distance, MediumStack stack,
                        OnPiece&& on_piece) {
  // Every shape but an index-matched boundary blocks the segment: one
  // any-hit query over those, then the boundary crossings alone for the media.
  if (scene.Occluded(Ray{origin, dir, distance}, kBlockingShapes)) return RGB(0);
  RGB tr(1.0);
  // A shadow ray never needs more crossings than nested boundaries allow;
  // the bound only protects against pathological geometry.
  for (int crossing = 0; crossing < 64; ++crossing) {
    Ray ray{origin, dir, distance};
    SurfaceHit hit;
    const bool found = scene.Intersect(ray, &hit, kPassThroughShapes);
    const double seg = found ? hit.t : distance;
    const int medium = stack.Current();
    if (medium >= 0) {
      const Medium& m = scene.media[size_t(medium)];
      const RGB piece = m.Transmittance(seg);
      tr *= piece;
      on_piece(m, piece);
    }
    if (tr.IsBlack() || !found) return tr;
    stack.Cross(scene, hit.shape, hit.n, dir);
    const double eps = SurfaceEpsilon(hit.p);
    origin = hit.p + dir * eps;
    distance -= hit.t + eps;
    if (distance <= 0) return tr;
  }
  return RGB(0);
}

inline RGB ShadowTransmittance(const Scene& scene, Vec3 origin, const Vec3& dir, double distance,
                               MediumStack stack) {
  return ShadowTransmittance(scene, origin, dir, distance, stack, [](const Medium&, const RGB&) {});
}

}  // namespace haze
