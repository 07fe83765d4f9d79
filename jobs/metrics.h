// Image error metrics used by `haze diff` and experiment reports.
#pragma once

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

}  // namespace haze
