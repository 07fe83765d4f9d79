// Pieces every path-sampling integrator shares: the path-length parameters
// and unbiased Russian roulette.
#pragma once

#include <vector>

#include "engine/core/rgb.h"
#include "engine/core/rng.h"
#include "integrators/registry.h"

namespace haze {

/// max_depth (surface + volume scattering events, -1: unlimited) and rr_depth.
std::vector<ParamSpec> PathLengthParams();

/// Russian roulette with survival probability q (clamped to 1): on survival
/// the throughput is divided by q, so the estimator stays unbiased. Decide on
/// the throughput without MIS weights or radiance eta^2 factors.
inline bool SurviveRussianRoulette(double q, Rng& rng, RGB& beta) {
  if (q >= 1) return true;
  if (rng.Uniform() >= q) return false;
  beta /= q;
  return true;
}

}  // namespace haze
