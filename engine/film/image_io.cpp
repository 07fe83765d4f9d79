#include "engine/film/image_io.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStdIO.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <stb/stb_image_write.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <fstream>
#include <set>
#include <stdexcept>
#include <string_view>

#include "engine/util/atomic_file.h"

namespace haze {
namespace {

constexpr std::array<const char*, 3> kComponents = {"R", "G", "B"};
constexpr const char* kDefaultLayer = "color";

// OpenEXR wants staticInitialize() before concurrent use; a function-local static makes it once-only
// and thread-safe even when several render jobs write images at the same time.
void InitOpenExr() {
  static const bool initialized = (Imf::staticInitialize(), true);
  (void)initialized;
}

std::runtime_error PathError(const char* what, const std::filesystem::path& path, const std::string& why) {
  return std::runtime_error(std::string(what) + " '" + path.string() + "': " + why);
}

size_t PixelCount(int width, int height) { return static_cast<size_t>(width) * static_cast<size_t>(height); }

void ValidateLayer(const ImageLayer& layer) {
  if (layer.width <= 0 || layer.height <= 0) {
    throw std::invalid_argument("image layer '" + layer.name + "' has empty size " +
                                std::to_string(layer.width) + "x" + std::to_string(layer.height));
  }
  if (layer.rgb.size() != 3 * PixelCount(layer.width, layer.height)) {
    throw std::invalid_argument("image layer '" + layer.name + "' has " + std::to_string(layer.rgb.size()) +
                                " floats, expected 3 * " + std::to_string(layer.width) + " * " +
                                std::to_string(layer.height));
  }
}

void ValidateImage(const ImageFile& image) {
  if (image.layers.empty()) throw std::invalid_argument("image has no layers");
  std::set<std::string> names;
  const ImageLayer& first = image.layers.front();
  for (const ImageLayer& layer : image.layers) {
    if (layer.name.empty()) throw std::invalid_argument("image layer with empty name");
    if (!names.insert(layer.name).second) {
      throw std::invalid_argument("duplicate image layer name '" + layer.name + "'");
    }
    ValidateLayer(layer);
    if (layer.width != first.width || layer.height != first.height) {
      throw std::invalid_argument("image layer '" + layer.name + "' is " + std::to_string(layer.width) + "x" +
                                  std::to_string(layer.height) + " but layer '" + first.name + "' is " +
                                  std::to_string(first.width) + "x" + std::to_string(first.height));
    }
  }
  for (const auto& [key, value] : image.attributes) {
    if (key.empty()) throw std::invalid_argument("image attribute with empty name");
    if (IsReservedExrAttributeName(key)) {
      throw std::invalid_argument("image attribute name '" + key + "' is reserved by the EXR format");
    }
  }
}

// Splits "diffuse.R" into {"diffuse", 0}; bare "R" maps to the default layer. Returns -1 for channels
// that are not an R/G/B component.
int SplitChannelName(const std::string& channel, std::string* layer) {
  const size_t dot = channel.rfind('.');
  const std::string component = dot == std::string::npos ? channel : channel.substr(dot + 1);
  for (int c = 0; c < 3; ++c) {
    if (component == kComponents[c]) {
      *layer = dot == std::string::npos ? std::string(kDefaultLayer) : channel.substr(0, dot);
      return layer->empty() ? -1 : c;
    }
  }
  return -1;
}

// The preview mapping shared by WritePngPreview and EncodePng: value * 2^exposure_stops, clamped to
// [0, 1], sRGB encoded; any non-finite component turns the pixel magenta.
std::vector<uint8_t> ToSrgb8(const ImageLayer& layer, double exposure_stops) {
  ValidateLayer(layer);
  if (!std::isfinite(exposure_stops)) throw std::invalid_argument("PNG preview exposure must be finite");
  const double scale = std::exp2(exposure_stops);
  const size_t pixels = PixelCount(layer.width, layer.height);
  if (pixels > static_cast<size_t>(INT32_MAX / 3)) throw std::invalid_argument("PNG preview too large");

  std::vector<uint8_t> bytes(3 * pixels);
  for (size_t p = 0; p < pixels; ++p) {
    const float* in = &layer.rgb[3 * p];
    uint8_t* out = &bytes[3 * p];
    if (!std::isfinite(in[0]) || !std::isfinite(in[1]) || !std::isfinite(in[2])) {
      out[0] = 255, out[1] = 0, out[2] = 255;
      continue;
    }
    for (int c = 0; c < 3; ++c) {
      const double linear = std::clamp(static_cast<double>(in[c]) * scale, 0.0, 1.0);
      out[c] = static_cast<uint8_t>(std::lround(LinearToSrgb(linear) * 255.0));
    }
  }
  return bytes;
}

}  // namespace

bool IsReservedExrAttributeName(const std::string& name) {
  // Required header attributes plus the multi-part/tiled ones: a string under any of these names would
  // either clash in type with what OpenEXR writes or mislead readers about the file layout.
  static const std::set<std::string> kReserved = {"channels",
                                                  "compression",
                                                  "dataWindow",
                                                  "displayWindow",
                                                  "lineOrder",
                                                  "pixelAspectRatio",
                                                  "screenWindowCenter",
                                                  "screenWindowWidth",
                                                  "tiles",
                                                  "chunkCount",
                                                  "name",
                                                  "type",
                                                  "version",
                                                  "preview"};
  return kReserved.count(name) != 0;
}

double LinearToSrgb(double linear) {
  if (linear <= 0.0031308) return 12.92 * linear;
  return 1.055 * std::pow(linear, 1.0 / 2.4) - 0.055;
}

void WriteExr(const std::filesystem::path& path, const ImageFile& image) {
  ValidateImage(image);  // Outside the try: caller mistakes stay std::invalid_argument.
  InitOpenExr();
  const int width = image.layers.front().width;
  const int height = image.layers.front().height;
  try {
    WriteFileAtomically(path, [&](const std::filesystem::path& tmp) {
      Imf::Header header(width, height);  // Data and display window (0,0)-(w-1,h-1), INCREASING_Y.
      header.compression() = Imf::ZIP_COMPRESSION;
      for (const auto& [key, value] : image.attributes) header.insert(key, Imf::StringAttribute(value));

      Imf::FrameBuffer frame_buffer;
      const size_t x_stride = 3 * sizeof(float);
      const size_t y_stride = x_stride * static_cast<size_t>(width);
      for (const ImageLayer& layer : image.layers) {
        for (int c = 0; c < 3; ++c) {
          const std::string channel = layer.name + "." + kComponents[c];
          header.channels().insert(channel, Imf::Channel(Imf::FLOAT));
          frame_buffer.insert(channel, Imf::Slice::Make(Imf::FLOAT, layer.rgb.data() + c, header.dataWindow(),
                                                        x_stride, y_stride));
        }
      }

      // Own the std::ofstream so its state can be checked after OutputFile is destroyed: the destructor
      // writes the line offset table and swallows any error, which would otherwise go unnoticed.
      errno = 0;  // the stream keeps no error code: errno, when set, holds the reason of a failed write
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out) throw std::runtime_error("cannot open temporary file '" + tmp.string() + "'");
      {
        Imf::StdOFStream stream(out, tmp.c_str());
        Imf::OutputFile file(stream, header);
        file.setFrameBuffer(frame_buffer);
        file.writePixels(height);
      }
      out.flush();
      out.close();
      if (!out)
        throw std::runtime_error(std::string("write failed: ") +
                                 (errno ? std::strerror(errno) : "I/O error"));
    });
  } catch (const std::exception& e) {
    throw PathError("cannot write EXR", path, e.what());
  }
}

ImageFile ReadExr(const std::filesystem::path& path) {
  InitOpenExr();
  try {
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    const Imath::Box2i data_window = header.dataWindow();
    const int64_t w64 = int64_t{data_window.max.x} - data_window.min.x + 1;
    const int64_t h64 = int64_t{data_window.max.y} - data_window.min.y + 1;
    if (w64 <= 0 || h64 <= 0 || w64 > INT32_MAX || h64 > INT32_MAX) {
      throw std::runtime_error("invalid data window");
    }
    const int width = static_cast<int>(w64);
    const int height = static_cast<int>(h64);

    // Map layer name -> which components exist; explicit "color.X" beats bare "X".
    std::map<std::string, std::array<std::string, 3>> sources;
    for (auto it = header.channels().begin(); it != header.channels().end(); ++it) {
      std::string layer;
      const int c = SplitChannelName(it.name(), &layer);
      if (c < 0) continue;
      if (it.channel().xSampling != 1 || it.channel().ySampling != 1) {
        throw std::runtime_error(std::string("subsampled channel '") + it.name() + "' is not supported");
      }
      std::string& source = sources[layer][c];
      const bool bare = std::string(it.name()) == kComponents[c];
      if (source.empty() || !bare) source = it.name();
    }

    ImageFile image;
    image.layers.reserve(sources.size());
    auto add_layer = [&](const std::string& name) {
      ImageLayer& layer = image.layers.emplace_back();
      layer.name = name;
      layer.width = width;
      layer.height = height;
      layer.rgb.assign(3 * PixelCount(width, height), 0.0f);
    };
    if (sources.count(kDefaultLayer)) add_layer(kDefaultLayer);
    for (const auto& entry : sources) {
      if (entry.first != kDefaultLayer) add_layer(entry.first);
    }

    // Layers are fully allocated above, so the slice pointers below stay valid while reading.
    Imf::FrameBuffer frame_buffer;
    const size_t x_stride = 3 * sizeof(float);
    const size_t y_stride = x_stride * static_cast<size_t>(width);
    for (ImageLayer& layer : image.layers) {
      const auto& channels = sources.at(layer.name);
      for (int c = 0; c < 3; ++c) {
        if (channels[c].empty()) continue;  // Stays zero.
        frame_buffer.insert(
            channels[c], Imf::Slice::Make(Imf::FLOAT, layer.rgb.data() + c, data_window, x_stride, y_stride));
      }
    }
    file.setFrameBuffer(frame_buffer);
    if (!image.layers.empty()) file.readPixels(data_window.min.y, data_window.max.y);
    // Truncated pixel data makes readPixels throw, but a file whose writer died before filling in the
    // line offset table can still decode (OpenEXR rebuilds the table); refuse it as unfinished.
    if (!file.isComplete()) throw std::runtime_error("file is incomplete (line offset table never written)");

    for (auto it = header.begin(); it != header.end(); ++it) {
      const Imf::Attribute& attribute = it.attribute();
      if (std::string(attribute.typeName()) != Imf::StringAttribute::staticTypeName()) continue;
      // Skipping reserved names keeps ReadExr output always acceptable to WriteExr.
      if (IsReservedExrAttributeName(it.name())) continue;
      image.attributes[it.name()] = static_cast<const Imf::StringAttribute&>(attribute).value();
    }
    return image;
  } catch (const std::exception& e) {
    throw PathError("cannot read EXR", path, e.what());
  }
}

std::vector<uint8_t> EncodePngRgb8(int width, int height, const std::vector<uint8_t>& rgb) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("PNG has empty size");
  if (PixelCount(width, height) > static_cast<size_t>(INT32_MAX / 3))
    throw std::invalid_argument("PNG too large");
  if (rgb.size() != 3 * PixelCount(width, height)) {
    throw std::invalid_argument("PNG data has " + std::to_string(rgb.size()) + " bytes, expected 3 * " +
                                std::to_string(width) + " * " + std::to_string(height));
  }
  std::vector<uint8_t> png;
  auto append = [](void* context, void* data, int size) {
    auto* out = static_cast<std::vector<uint8_t>*>(context);
    out->insert(out->end(), static_cast<const uint8_t*>(data), static_cast<const uint8_t*>(data) + size);
  };
  if (!stbi_write_png_to_func(append, &png, width, height, 3, rgb.data(), 3 * width)) {
    throw std::runtime_error("stbi_write_png_to_func failed");
  }
  return png;
}

std::vector<uint8_t> EncodePng(const ImageLayer& layer, double exposure_stops) {
  return EncodePngRgb8(layer.width, layer.height, ToSrgb8(layer, exposure_stops));
}

void WritePngPreview(const std::filesystem::path& path, const ImageLayer& layer, double exposure_stops) {
  // Encoded in memory (caller mistakes stay std::invalid_argument), then written checked: stbi_write_png
  // ignores fwrite and fclose errors, so a full disk would leave a truncated PNG. The write's errors name
  // the path and the reason: "cannot write '<path>': No space left on device".
  const std::vector<uint8_t> png = EncodePng(layer, exposure_stops);
  WriteBytesAtomically(path, {std::string_view(reinterpret_cast<const char*>(png.data()), png.size())});
}

}  // namespace haze
