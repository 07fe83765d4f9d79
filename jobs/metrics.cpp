#include "jobs/metrics.h"

#include <stdexcept>

namespace haze {

ImageDiff CompareLayers(const ImageLayer& a, const ImageLayer& b) {
  if (a.width != b.width || a.height != b.height)
    throw std::invalid_argument("images differ in size: " + std::to_string(a.width) + "x" +
                                std::to_string(a.height) + " vs " + std::to_string(b.width) + "x" +
                                std::to_string(b.height));
  ImageDiff d;
  d.pixels = a.width * a.height;
  const size_t n = a.rgb.size();
  for (size_t i = 0; i < n; ++i) {
    const double x = a.rgb[i], y = b.rgb[i];
    const double e = (x - y) * (x - y);
    d.mse += e;
    d.rel_mse += e / (y * y + 1e-2);
    d.mean_a += x;
    d.mean_b += y;
  }
  if (n > 0) {
    d.mse /= double(n);
    d.rel_mse /= double(n);
    d.mean_a /= double(n);
    d.mean_b /= double(n);
  }
  return d;
}

const ImageLayer& FindLayer(const ImageFile& image, const std::string& name, const std::string& file) {
  std::string names;
  for (const auto& l : image.layers) {
    if (l.name == name) return l;
    names += (names.empty() ? "" : ", ") + l.name;
  }
  throw std::invalid_argument(file + ": no layer \"" + name + "\"; layers: " + names);
}

}  // namespace haze
