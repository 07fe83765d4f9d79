// Image error metrics used by `haze diff` and experiment reports.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engine/film/image_io.h"

namespace haze {

struct ImageDiff {
  double mse = 0;                 // mean over pixels and channels of (a - b)^2
  double rel_mse = 0;             // mean of (a - b)^2 / (b^2 + 1e-2), b the reference
  double mean_a = 0, mean_b = 0;  // mean over pixels and channels
  int pixels = 0;
};

/// Compares image a against reference b (same size). Throws std::invalid_argument otherwise.
ImageDiff CompareLayers(const ImageLayer& a, const ImageLayer& b);

/// The named layer of an image file; throws std::invalid_argument listing the layers.
const ImageLayer& FindLayer(const ImageFile& image, const std::string& name, const std::string& file);

// ---------------------------------------------------------------------------------------------------
// Experiment metrics. Conventions shared by every function below:
//  - `a` is the image under test, `b` the reference; both must have the same size and rgb.size() ==
//    3*width*height, else std::invalid_argument naming both sizes.
//  - `mask`: empty = every pixel; otherwise width*height entries in rgb pixel order, nonzero = the
//    pixel is considered. Another size -> std::invalid_argument.
//  - A "value" is one channel of one pixel; means over values run over pixels*3 values.
//  - A term whose numerator is exactly 0 counts as 0 even if its denominator is 0 (so epsilon = 0 is
//    allowed and a == b == 0 never produces NaN).
// ---------------------------------------------------------------------------------------------------

struct MetricOptions {
  double epsilon = 1e-2;  // relMSE/MAPE denominators: (b^2 + epsilon), (|b| + epsilon). Must be >= 0.
  double firefly_k = 10;  // robust-sigma multiplier for the firefly threshold. Must be >= 0.
};

// Definitions, over the considered pixels (masked in):
//  - A pixel of `a` with any NaN/Inf channel is a "NaN/Inf pixel": it counts in
//    nan_fraction = (NaN/Inf pixels) / (considered pixels) and is excluded from every other metric.
//    Considered pixels whose reference has a non-finite channel (and `a` is finite) are excluded from
//    every metric, but not counted as NaN. `pixels` = considered pixels with both a and b finite.
//  - Over the remaining pixels*3 values (a, b one channel each):
//      mse      = mean (a-b)^2
//      rel_mse  = mean (a-b)^2 / (b^2 + eps)
//      mape     = mean |a-b| / (|b| + eps)
//      smape    = mean 2|a-b| / (|a| + |b|)        (a term with |a| + |b| == 0 counts as 0)
//      bias     = mean(a) - mean(b)
//      rel_bias = bias / mean(b)                   (0 if mean(b) == 0)
//  - fireflies: per pixel luminance L = (r+g+b)/3 and d = L(a) - L(b); med = median(d) (mean of the
//    two middle values for an even count), sigma = 1.4826 * median(|d - med|) (robust standard
//    deviation). A pixel is a firefly when d > med + k*sigma AND d > L(b), i.e. it is also more than
//    double its reference, which keeps a converged image from flagging noise-free pixels.
//  - With no considered pixels (or no finite ones) the corresponding metrics are 0.
struct LayerMetrics {
  double mse = 0, rel_mse = 0, smape = 0, mape = 0, bias = 0, rel_bias = 0, nan_fraction = 0;
  int64_t fireflies = 0;
  int64_t pixels = 0;
};

LayerMetrics ComputeMetrics(const ImageLayer& a, const ImageLayer& b, const std::vector<uint8_t>& mask,
                            const MetricOptions& o = {});

// Bias/variance split across independent seeds: images a_1..a_n (n >= 2, else std::invalid_argument;
// null pointers or size mismatches also throw) of the same reference b. Per value, m = mean_i a_i and
// s^2 = sample variance (n-1 denominator). Means over the values of the considered pixels where b and
// every a_i are finite (other pixels are skipped; `pixels` counts the used ones):
//   variance = mean s^2 / (b^2 + eps)                   relative variance of ONE seed's image
//   bias2    = mean ((m-b)^2 - s^2/n) / (b^2 + eps)     unbiased estimate of the relative squared bias;
//                                                       may be slightly negative, reported as is
//   rel_mse  = mean over seeds of rel_mse(a_i, b)       on the same pixels, so rel_mse == bias2 + variance
//                                                       up to rounding
struct SeedStatistics {
  double rel_mse = 0, bias2 = 0, variance = 0;
  int seeds = 0;
  int64_t pixels = 0;
};

SeedStatistics ComputeSeedStatistics(const std::vector<const ImageLayer*>& images, const ImageLayer& b,
                                     const std::vector<uint8_t>& mask, const MetricOptions& o = {});

// Time to reach an error threshold along a convergence curve of (seconds, rel_mse) points in ascending
// time (a decreasing time throws std::invalid_argument). Returns the first time the curve drops to
// <= threshold, interpolated linearly in log(t)-log(err) between the last point above and the first
// point at/below; if the first point is already at/below, its time; std::nullopt when never reached
// (or the curve is empty). Where the log-log line is undefined (either time <= 0, the error at/below
// <= 0, e.g. an exact 0 which counts as reached, threshold <= 0, or a non-finite error above), the
// time of the first point at/below is returned: the curve is known to have arrived by then.
std::optional<double> TimeToError(const std::vector<std::pair<double, double>>& curve, double threshold);

// False-colour relative error map for reports: per pixel e = mean over channels |a-b| / (|b| + eps),
// t = e / max_error clamped to [0, 1] (max_error must be > 0 and finite, else std::invalid_argument),
// mapped through a viridis-like ramp that interpolates linearly between five sRGB anchors at
// t = 0, 1/4, 1/2, 3/4, 1:
//   (70,0,85) dark purple, (60,80,140) blue, (35,145,140) teal, (95,200,100) green, (250,230,40) yellow
// (rounded to the nearest integer; luminance increases monotonically). Pixels where a (or b) has a
// NaN/Inf channel are magenta (255,0,255). Output: width*height*3 bytes of 8-bit RGB, rows top first.
std::vector<uint8_t> RelativeErrorMap(const ImageLayer& a, const ImageLayer& b, double max_error,
                                      const MetricOptions& o = {});

}  // namespace haze
