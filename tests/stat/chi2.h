// Pearson chi-square goodness-of-fit tests for the samplers of haze, in the
// style of Mitsuba 3 and pbrt-v4: draw N samples with fixed seeds, histogram
// them, integrate the claimed pdf numerically over every cell, pool cells
// whose expected count is too small for the chi-square approximation, and
// reject when the p-value falls below a Sidak-corrected significance.
//
// Every test checks, besides the histogram, that the pdf integrates to 1 over
// its domain (a wrong normalisation is a bug on its own) and that no sample
// lands where the pdf is zero or outside the domain (an "invalid" cell with
// expected count 0; nullopt from a sampler counts as such).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "engine/core/frame.h"
#include "engine/core/math.h"
#include "engine/core/rng.h"

namespace haze::stat {

// ---- Special functions ------------------------------------------------------

/// Regularized lower incomplete gamma P(a, x) = gamma(a, x) / Gamma(a).
double RegularizedGammaP(double a, double x);
/// Regularized upper incomplete gamma Q(a, x) = 1 - P(a, x), accurate also when tiny.
double RegularizedGammaQ(double a, double x);
/// P[X >= statistic] for X ~ chi-square with dof degrees of freedom.
double Chi2Survival(double statistic, int dof);
/// Per-test significance keeping the family-wise error rate of num_tests at alpha.
double SidakAlpha(int num_tests, double alpha = 0.01);

// ---- Quadrature -------------------------------------------------------------

/// Adaptive Simpson on [a, b] to absolute tolerance eps. The interval is first
/// split into 2^min_depth panels so narrow peaks are not stepped over. When
/// *budget (evaluations, shared by nested calls) runs out, refinement stops.
double AdaptiveSimpson(const std::function<double(double)>& f, double a, double b, double eps,
                       int min_depth = 3, int max_depth = 30, int64_t* budget = nullptr);

/// n + 1 equally spaced edges from lo to hi.
std::vector<double> UniformEdges(double lo, double hi, int n);

// ---- Test driver -------------------------------------------------------------

struct Chi2Options {
  std::string name = "chi2";
  uint64_t samples = 1'000'000;
  uint64_t seed = 1;                 // sample i uses Rng(seed + offset, 0, i), see SeedOffset()
  double alpha = 0.01;               // per-test significance (pass SidakAlpha(...))
  double min_expected = 5.0;         // cells expecting fewer samples are pooled
  double integral_tolerance = 1e-3;  // |integral of pdf - 1| allowed
  double quadrature_eps = 1e-9;      // absolute, per cell
  // pdf evaluations one test may spend: the tests here need <= 5e6; a pdf
  // that is not integrable would otherwise keep the quadrature busy for hours.
  int64_t quadrature_budget = 100'000'000;
  int worst_cells = 12;  // rows of the failure table
};

struct Chi2Result {
  double statistic = 0;
  int dof = 0;
  double p_value = 0;
  double alpha = 0;
  double pdf_integral = 1;  // integral of the pdf over the domain
  uint64_t invalid = 0;     // samples outside the domain / nullopt
  bool passed = false;
  std::string report;  // one summary line; on failure also the worst cells
};

/// Added to every seed: the environment variable HAZE_CHI2_SEED_OFFSET, or 0.
/// Re-running a suite with a few offsets shows its false-alarm rate.
uint64_t SeedOffset();

/// Core: Pearson test of observed counts against expected counts (same length,
/// sum of expected == number of samples). Cells with expected 0 must be empty.
/// label(i) names cell i in the failure table.
Chi2Result Chi2FromCounts(const std::vector<double>& observed, const std::vector<double>& expected,
                          const std::function<std::string(size_t)>& label, const Chi2Options& opt);

/// Two uniform numbers in [0, 1).
inline Point2 NextPoint2(Rng& rng) {
  const double x = rng.Uniform();
  return {x, rng.Uniform()};
}

/// Cells on the sphere: (cos theta, phi) measured in `frame`, a product grid of
/// cos_edges (ascending from -1 to 1) and phi_bins equal slices. With uniform
/// cos edges every cell has the same solid angle.
struct SphereBins {
  Frame frame;
  std::vector<double> cos_edges = UniformEdges(-1, 1, 10);
  int phi_bins = 20;
};

using DirectionSampler = std::function<std::optional<Vec3>(Rng&)>;
using DirectionPdf = std::function<double(const Vec3&)>;  // solid-angle density

/// Directions: pdf integrated over each cell in (cos theta, phi), where
/// d(omega) = d(cos theta) d(phi). Samples must be unit vectors.
Chi2Result SphereChi2Test(const DirectionSampler& sample, const DirectionPdf& pdf, const SphereBins& bins,
                          const Chi2Options& opt);

/// Scalars on [edges.front(), edges.back()], cells between consecutive edges.
Chi2Result IntervalChi2Test(const std::function<std::optional<double>(Rng&)>& sample,
                            const std::function<double(double)>& pdf, const std::vector<double>& edges,
                            const Chi2Options& opt);

/// Points on the rectangle [lo, hi] with an nx x ny grid of cells.
Chi2Result Grid2DChi2Test(const std::function<std::optional<Point2>(Rng&)>& sample,
                          const std::function<double(Point2)>& pdf, Point2 lo, Point2 hi, int nx, int ny,
                          const Chi2Options& opt);

/// Barycentrics (b0, b1) claimed uniform over the triangle b0, b1 >= 0,
/// b0 + b1 <= 1: a grid x grid lattice over the unit square, expected counts
/// proportional to the exact area of each cell inside the triangle.
Chi2Result BarycentricChi2Test(const std::function<std::optional<Point2>(Rng&)>& sample, int grid,
                               const Chi2Options& opt);

/// K outcomes: sample returns an index in [0, K), anything else is invalid.
Chi2Result DiscreteChi2Test(const std::function<int(Rng&)>& sample, const std::vector<double>& probabilities,
                            const Chi2Options& opt);

}  // namespace haze::stat
