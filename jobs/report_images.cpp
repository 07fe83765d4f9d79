#include "jobs/report_images.h"

#include <algorithm>
#include <cmath>
#include <system_error>

#include "jobs/metrics.h"
#include "jobs/report_charts.h"

namespace haze::report {

namespace fs = std::filesystem;

LoadedImage LoadColor(const fs::path& dir, const std::string& relative) {
  if (relative.empty()) return {std::nullopt, "no image"};
  const fs::path path = dir / relative;
  std::error_code ec;
  if (!fs::exists(path, ec)) return {std::nullopt, "missing " + relative};
  try {
    ImageFile file = ReadExr(path);
    for (ImageLayer& layer : file.layers)
      if (layer.name == "color") return {std::move(layer), ""};
    return {std::nullopt, "no color layer in " + relative};
  } catch (const std::exception& e) {
    return {std::nullopt, e.what()};
  }
}

std::string Base64(const std::vector<uint8_t>& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const uint32_t n = (uint32_t{bytes[i]} << 16) | (i + 1 < bytes.size() ? uint32_t{bytes[i + 1]} << 8 : 0) |
                       (i + 2 < bytes.size() ? uint32_t{bytes[i + 2]} : 0);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(n >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[n & 63] : '=';
  }
  return out;
}

// An <img> of a PNG, upscaled (pixelated) to at least min_size CSS pixels wide so small renders and
// crops stay inspectable pixel by pixel.
std::string ImgTag(const std::vector<uint8_t>& png, int width, int height, int min_scale, int min_size,
                   const std::string& alt) {
  const int scale = std::max(min_scale, (min_size + width - 1) / width);
  return "<img class=\"px\" src=\"data:image/png;base64," + Base64(png) + "\" width=\"" +
         std::to_string(width * scale) + "\" height=\"" + std::to_string(height * scale) + "\" alt=\"" +
         EscapeHtml(alt) + "\">";
}

std::string Placeholder(const std::string& text) {
  return "<div class=\"placeholder\">" + EscapeHtml(text) + "</div>";
}

std::string Tile(const std::string& content, const std::string& caption) {
  return "<figure class=\"tile\">" + content + "<figcaption>" + caption + "</figcaption></figure>";
}

// Exposure putting the 99th percentile of the brightest channel at white, in half stops, so dim and
// bright scenes are both visible; all images of a block share it.
double AutoExposure(const ImageLayer& layer) {
  std::vector<float> peaks;
  for (size_t p = 0; p + 2 < layer.rgb.size(); p += 3) {
    const float m = std::max({layer.rgb[p], layer.rgb[p + 1], layer.rgb[p + 2]});
    if (std::isfinite(m)) peaks.push_back(m);
  }
  if (peaks.empty()) return 0;
  auto nth = peaks.begin() + static_cast<std::ptrdiff_t>(0.99 * (peaks.size() - 1));
  std::nth_element(peaks.begin(), nth, peaks.end());
  if (!(*nth > 0)) return 0;
  return std::clamp(std::round(-2 * std::log2(double{*nth})) / 2, -20.0, 20.0) + 0.0;  // + 0.0: no "-0"
}

// Per-pixel relative error as RelativeErrorMap (jobs/metrics) colours it: mean_c |a - ref| / (|ref| +
// eps), +inf where either image is not finite. The values set the shared scale and pick the crop.
std::vector<double> PixelErrors(const ImageLayer& a, const ImageLayer& ref, double epsilon) {
  std::vector<double> error(static_cast<size_t>(a.width) * a.height, 0.0);
  for (size_t p = 0; p < error.size(); ++p) {
    for (int c = 0; c < 3; ++c) {
      const double x = a.rgb[3 * p + c], y = ref.rgb[3 * p + c];
      if (!std::isfinite(x) || !std::isfinite(y))
        error[p] = INFINITY;
      else if (x != y)  // An exact match is 0 even with epsilon 0.
        error[p] += std::abs(x - y) / (std::abs(y) + epsilon) / 3;
    }
  }
  return error;
}

MetricOptions ErrorOptions(double epsilon) {
  MetricOptions o;
  o.epsilon = epsilon;
  return o;
}

// The colour scale, drawn by RelativeErrorMap itself on a ramp of known errors so it cannot drift from
// the maps.
std::string ColorBar(double max_error, double epsilon) {
  constexpr int kSteps = 256;
  ImageLayer ref{"color", kSteps, 1, std::vector<float>(3 * kSteps, 1.0f)};
  ImageLayer ramp = ref;
  for (int i = 0; i < kSteps; ++i)
    for (int c = 0; c < 3; ++c)
      ramp.rgb[3 * i + c] = static_cast<float>(1 + (i + 0.5) / kSteps * max_error * (1 + epsilon));
  const std::vector<uint8_t> png =
      EncodePngRgb8(kSteps, 1, RelativeErrorMap(ramp, ref, max_error, ErrorOptions(epsilon)));
  return "<div class=\"colorbar\"><span>0</span><img src=\"data:image/png;base64," + Base64(png) +
         "\" width=\"256\" height=\"14\" alt=\"colour scale\"><span>&ge; " +
         EscapeHtml(FormatNumber(max_error)) +
         "</span> <span class=\"note\">mean over RGB; magenta = NaN/Inf</span></div>";
}

ImageLayer Crop(const ImageLayer& layer, int x0, int y0, int w, int h) {
  ImageLayer out{layer.name, w, h, std::vector<float>(3 * static_cast<size_t>(w) * h)};
  for (int y = 0; y < h; ++y)
    std::copy_n(&layer.rgb[3 * (static_cast<size_t>(y0 + y) * layer.width + x0)], 3 * w,
                &out.rgb[3 * size_t(y) * w]);
  return out;
}

// Rounds up to 1, 2 or 5 times a power of ten, so colour-bar limits read well.
double NiceCeil(double v) {
  if (!(v > 0) || !std::isfinite(v)) return 1;
  const double decade = std::pow(10.0, std::floor(std::log10(v)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * decade >= v * (1 - 1e-9)) return m * decade;
  return 10 * decade;
}

// Top-left corner of the cw x ch window with the largest sum of errors, each capped at `cap` (non-finite
// ones count as `cap`): the region that looks worst in the error map, not one stray firefly.
std::pair<int, int> WorstWindow(const std::vector<double>& error, int w, int h, int cw, int ch, double cap) {
  std::vector<double> sat(static_cast<size_t>(w + 1) * (h + 1), 0.0);  // Summed-area table.
  auto at = [&](int x, int y) -> double& { return sat[static_cast<size_t>(y) * (w + 1) + x]; };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double e = error[static_cast<size_t>(y) * w + x];
      at(x + 1, y + 1) = (std::isfinite(e) ? std::min(e, cap) : cap) + at(x, y + 1) + at(x + 1, y) - at(x, y);
    }
  std::pair<int, int> best{0, 0};
  double best_sum = -1;
  for (int y = 0; y + ch <= h; ++y)
    for (int x = 0; x + cw <= w; ++x) {
      const double sum = at(x + cw, y + ch) - at(x, y + ch) - at(x + cw, y) + at(x, y);
      if (sum > best_sum) best_sum = sum, best = {x, y};
    }
  return best;
}

}  // namespace haze::report
