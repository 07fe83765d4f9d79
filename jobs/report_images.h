// Images in the experiment report (jobs/report.cpp): loading a result's
// colour layer, inline PNG tags, exposure, per-pixel error maps, their colour
// bar, and the crop of the worst-looking window.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engine/film/image_io.h"
#include "jobs/metrics.h"

namespace haze::report {

struct LoadedImage {
  std::optional<ImageLayer> color;
  std::string problem;  // why there is no image
};

/// The "color" layer of dir / relative, or why there is none.
LoadedImage LoadColor(const std::filesystem::path& dir, const std::string& relative);

std::string Base64(const std::vector<uint8_t>& bytes);

/// An <img> of a PNG, upscaled (pixelated) to at least min_size CSS pixels
/// wide so small renders and crops stay inspectable pixel by pixel.
std::string ImgTag(const std::vector<uint8_t>& png, int width, int height, int min_scale, int min_size,
                   const std::string& alt);

std::string Placeholder(const std::string& text);
std::string Tile(const std::string& content, const std::string& caption);

/// Exposure (half stops) putting the 99th percentile of the brightest
/// channel at white.
double AutoExposure(const ImageLayer& layer);

/// Per-pixel relative error as RelativeErrorMap colours it (+inf where
/// either image is not finite).
std::vector<double> PixelErrors(const ImageLayer& a, const ImageLayer& ref, double epsilon);

MetricOptions ErrorOptions(double epsilon);

/// The error maps' colour scale, drawn by RelativeErrorMap itself.
std::string ColorBar(double max_error, double epsilon);

ImageLayer Crop(const ImageLayer& layer, int x0, int y0, int w, int h);

/// Rounds up to 1, 2 or 5 times a power of ten.
double NiceCeil(double v);

/// Top-left corner of the cw x ch window with the largest sum of capped
/// errors.
std::pair<int, int> WorstWindow(const std::vector<double>& error, int w, int h, int cw, int ch, double cap);

}  // namespace haze::report
