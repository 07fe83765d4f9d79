// Film output: multi-layer float EXR (lossless, the data of record) and 8-bit PNG previews.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace haze {

struct ImageLayer {
  std::string name;
  int width = 0, height = 0;
  std::vector<float> rgb;  // Row-major, top row first, 3 floats per pixel.
};

struct ImageFile {
  std::vector<ImageLayer> layers;
  std::map<std::string, std::string> attributes;  // Stored as EXR string attributes.
};

// Writes one scanline EXR, ZIP compressed, with FLOAT channels `<layer>.R/G/B` for every layer in the
// given order. Atomic: an interrupted write never leaves a partial file at `path`.
// Throws std::invalid_argument for an empty or inconsistent image (no layers, empty/duplicate layer
// names, layers of different sizes, rgb of the wrong length) and for attribute names that collide with
// structural EXR header attributes ("channels", "dataWindow", ...). Throws std::runtime_error naming
// `path` if OpenEXR or the filesystem fails.
void WriteExr(const std::filesystem::path& path, const ImageFile& image);

// Reads every layer of an EXR (any pixel type, converted to float). Channels `X.R/X.G/X.B` form layer
// X, bare `R/G/B` form layer "color" (an explicit `color.*` channel wins over a bare one); missing
// components read as zero and other channels (`A`, `Y`, `X.Z`...) are ignored. Layers come back with
// "color" first, then alphabetically. All string attributes except the reserved names are returned.
// Throws std::runtime_error naming `path` on any failure, including incomplete (truncated) files.
ImageFile ReadExr(const std::filesystem::path& path);

// Writes an 8-bit sRGB PNG of value * 2^exposure_stops, clamped to [0, 1]. Pixels with any NaN or Inf
// component become magenta (255, 0, 255) so they stand out. Atomic like WriteExr.
void WritePngPreview(const std::filesystem::path& path, const ImageLayer& layer, double exposure_stops = 0.0);

// The same PNG as WritePngPreview, in memory (for reports that embed images as data: URIs).
std::vector<uint8_t> EncodePng(const ImageLayer& layer, double exposure_stops);

// PNG of 8-bit RGB pixels (row-major, top row first, 3 bytes per pixel). Throws std::invalid_argument
// for an empty size or rgb of the wrong length.
std::vector<uint8_t> EncodePngRgb8(int width, int height, const std::vector<uint8_t>& rgb);

// True for header attribute names that WriteExr refuses (owned by the EXR format itself).
bool IsReservedExrAttributeName(const std::string& name);

// Piecewise sRGB encoding of a linear value in [0, 1] (IEC 61966-2-1), exposed for tests and tools.
double LinearToSrgb(double linear);

}  // namespace haze
