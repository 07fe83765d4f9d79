#include "jobs/metrics.h"

#include <algorithm>
#include <cmath>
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

namespace {

std::string SizeString(const ImageLayer& l) {
  return std::to_string(l.width) + "x" + std::to_string(l.height);
}

int64_t PixelCount(const ImageLayer& l) { return int64_t(l.width) * int64_t(l.height); }

// Checks what every metric needs before it indexes rgb: equal sizes and consistent buffers.
void CheckPair(const ImageLayer& a, const ImageLayer& b) {
  if (a.width != b.width || a.height != b.height)
    throw std::invalid_argument("images differ in size: " + SizeString(a) + " vs " + SizeString(b));
  for (const ImageLayer* l : {&a, &b})
    if (l->width < 0 || l->height < 0 || int64_t(l->rgb.size()) != 3 * PixelCount(*l))
      throw std::invalid_argument("image layer \"" + l->name + "\" (" + SizeString(*l) + ") has " +
                                  std::to_string(l->rgb.size()) + " floats, expected 3 per pixel");
}

void CheckMask(const std::vector<uint8_t>& mask, const ImageLayer& l) {
  if (!mask.empty() && int64_t(mask.size()) != PixelCount(l))
    throw std::invalid_argument("mask has " + std::to_string(mask.size()) + " entries, image " +
                                SizeString(l) + " has " + std::to_string(PixelCount(l)) + " pixels");
}

void CheckOptions(const MetricOptions& o) {
  if (!(o.epsilon >= 0) || !std::isfinite(o.epsilon))
    throw std::invalid_argument("metric epsilon must be finite and >= 0, got " + std::to_string(o.epsilon));
  if (!(o.firefly_k >= 0) || !std::isfinite(o.firefly_k))
    throw std::invalid_argument("firefly_k must be finite and >= 0, got " + std::to_string(o.firefly_k));
}

bool Included(const std::vector<uint8_t>& mask, int64_t i) { return mask.empty() || mask[size_t(i)] != 0; }

bool Finite(const float* p) { return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]); }

// An exact-zero numerator contributes 0 whatever the denominator: a == b must never yield 0/0.
double Ratio(double num, double den) { return num == 0 ? 0.0 : num / den; }

double Luminance(const float* p) { return (double(p[0]) + double(p[1]) + double(p[2])) / 3.0; }

// Median by selection; takes a copy because nth_element reorders.
double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + ptrdiff_t(mid), v.end());
  const double upper = v[mid];
  if (v.size() % 2 == 1) return upper;
  const double lower = *std::max_element(v.begin(), v.begin() + ptrdiff_t(mid));
  return 0.5 * (lower + upper);
}

// Viridis-like ramp anchors (chosen by hand, see metrics.h), evenly spaced in t.
constexpr uint8_t kRamp[5][3] = {{70, 0, 85}, {60, 80, 140}, {35, 145, 140}, {95, 200, 100}, {250, 230, 40}};

void RampColor(double t, uint8_t* out) {
  t = t > 0 ? std::min(t, 1.0) : 0.0;  // also maps NaN to 0 (cannot happen for finite inputs)
  const double s = t * 4;
  const int i = std::min(int(s), 3);
  const double f = s - i;
  for (int c = 0; c < 3; ++c)
    out[c] = uint8_t(std::lround(kRamp[i][c] + f * (double(kRamp[i + 1][c]) - kRamp[i][c])));
}

}  // namespace

LayerMetrics ComputeMetrics(const ImageLayer& a, const ImageLayer& b, const std::vector<uint8_t>& mask,
                            const MetricOptions& o) {
  CheckPair(a, b);
  CheckMask(mask, a);
  CheckOptions(o);
  LayerMetrics m;
  int64_t considered = 0, non_finite = 0;
  double sum_diff = 0, sum_b = 0;
  std::vector<double> dlum, ref_lum;  // per finite pixel, for the firefly test
  const int64_t n = PixelCount(a);
  for (int64_t i = 0; i < n; ++i) {
    if (!Included(mask, i)) continue;
    ++considered;
    const float* pa = &a.rgb[size_t(3 * i)];
    const float* pb = &b.rgb[size_t(3 * i)];
    if (!Finite(pa)) {
      ++non_finite;
      continue;
    }
    if (!Finite(pb)) continue;  // a broken reference says nothing about a
    ++m.pixels;
    for (int c = 0; c < 3; ++c) {
      const double x = pa[c], y = pb[c], e = x - y;
      m.mse += e * e;
      m.rel_mse += Ratio(e * e, y * y + o.epsilon);
      m.mape += Ratio(std::abs(e), std::abs(y) + o.epsilon);
      m.smape += Ratio(2 * std::abs(e), std::abs(x) + std::abs(y));
      sum_diff += e;
      sum_b += y;
    }
    ref_lum.push_back(Luminance(pb));
    dlum.push_back(Luminance(pa) - ref_lum.back());
  }
  if (considered > 0) m.nan_fraction = double(non_finite) / double(considered);
  if (m.pixels == 0) return m;

  const double values = 3.0 * double(m.pixels);
  m.mse /= values;
  m.rel_mse /= values;
  m.mape /= values;
  m.smape /= values;
  m.bias = sum_diff / values;  // == mean(a) - mean(b), without cancelling two large means
  const double mean_b = sum_b / values;
  m.rel_bias = mean_b != 0 ? m.bias / mean_b : 0.0;

  const double med = Median(dlum);
  std::vector<double> dev(dlum.size());
  for (size_t i = 0; i < dlum.size(); ++i) dev[i] = std::abs(dlum[i] - med);
  const double threshold = med + o.firefly_k * 1.4826 * Median(std::move(dev));
  for (size_t i = 0; i < dlum.size(); ++i)
    if (dlum[i] > threshold && dlum[i] > ref_lum[i]) ++m.fireflies;
  return m;
}

SeedStatistics ComputeSeedStatistics(const std::vector<const ImageLayer*>& images, const ImageLayer& b,
                                     const std::vector<uint8_t>& mask, const MetricOptions& o) {
  if (images.size() < 2)
    throw std::invalid_argument("seed statistics need at least 2 images, got " +
                                std::to_string(images.size()));
  for (const ImageLayer* img : images) {
    if (!img) throw std::invalid_argument("seed statistics: null image");
    CheckPair(*img, b);
  }
  CheckMask(mask, b);
  CheckOptions(o);
  SeedStatistics s;
  s.seeds = int(images.size());
  const double n = double(images.size());
  const int64_t count = PixelCount(b);
  for (int64_t i = 0; i < count; ++i) {
    if (!Included(mask, i)) continue;
    const size_t base = size_t(3 * i);
    bool finite = Finite(&b.rgb[base]);
    for (const ImageLayer* img : images) finite = finite && Finite(&img->rgb[base]);
    if (!finite) continue;
    ++s.pixels;
    for (size_t c = base; c < base + 3; ++c) {
      const double y = b.rgb[c], w = y * y + o.epsilon;
      double mean = 0, sq_err = 0;
      for (const ImageLayer* img : images) {
        mean += img->rgb[c];
        sq_err += (img->rgb[c] - y) * (img->rgb[c] - y);
      }
      mean /= n;
      double s2 = 0;  // two passes: n is small and this avoids cancellation in E[x^2] - E[x]^2
      for (const ImageLayer* img : images) s2 += (img->rgb[c] - mean) * (img->rgb[c] - mean);
      s2 /= n - 1;
      s.variance += Ratio(s2, w);
      s.bias2 += Ratio((mean - y) * (mean - y) - s2 / n, w);
      s.rel_mse += Ratio(sq_err / n, w);
    }
  }
  if (s.pixels > 0) {
    const double values = 3.0 * double(s.pixels);
    s.variance /= values;
    s.bias2 /= values;
    s.rel_mse /= values;
  }
  return s;
}

std::optional<double> TimeToError(const std::vector<std::pair<double, double>>& curve, double threshold) {
  for (size_t i = 1; i < curve.size(); ++i)
    if (curve[i].first < curve[i - 1].first)
      throw std::invalid_argument(
          "convergence curve times must ascend: " + std::to_string(curve[i - 1].first) + " then " +
          std::to_string(curve[i].first));
  for (size_t i = 0; i < curve.size(); ++i) {
    const auto [t1, e1] = curve[i];
    if (!(e1 <= threshold)) continue;  // NaN errors never count as reached
    if (i == 0) return t1;
    const auto [t0, e0] = curve[i - 1];  // e0 > threshold >= e1
    if (t0 <= 0 || t1 <= 0 || e1 <= 0 || threshold <= 0 || !std::isfinite(e0)) return t1;
    const double f = std::log(threshold / e0) / std::log(e1 / e0);  // in (0, 1]
    return std::exp(std::log(t0) + f * (std::log(t1) - std::log(t0)));
  }
  return std::nullopt;
}

std::vector<uint8_t> RelativeErrorMap(const ImageLayer& a, const ImageLayer& b, double max_error,
                                      const MetricOptions& o) {
  CheckPair(a, b);
  CheckOptions(o);
  if (!(max_error > 0) || !std::isfinite(max_error))
    throw std::invalid_argument("error map max_error must be finite and > 0, got " +
                                std::to_string(max_error));
  const int64_t n = PixelCount(a);
  std::vector<uint8_t> out(size_t(3 * n));
  for (int64_t i = 0; i < n; ++i) {
    const float* pa = &a.rgb[size_t(3 * i)];
    const float* pb = &b.rgb[size_t(3 * i)];
    uint8_t* px = &out[size_t(3 * i)];
    if (!Finite(pa) || !Finite(pb)) {
      px[0] = 255, px[1] = 0, px[2] = 255;
      continue;
    }
    double e = 0;
    for (int c = 0; c < 3; ++c)
      e += Ratio(std::abs(double(pa[c]) - pb[c]), std::abs(double(pb[c])) + o.epsilon);
    RampColor(e / 3 / max_error, px);
  }
  return out;
}

}  // namespace haze
