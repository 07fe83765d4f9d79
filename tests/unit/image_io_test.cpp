#include <gtest/gtest.h>
#include <stb/stb_image.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/film/image_io.h"
#include "engine/util/atomic_file.h"
#include "tests/common/temp_dir.h"

namespace haze {
namespace {

namespace fs = std::filesystem;

using test::TempDir;

ImageLayer MakeLayer(const std::string& name, int width, int height, float seed) {
  ImageLayer layer{name, width, height, std::vector<float>(3 * static_cast<size_t>(width) * height)};
  // Spread values over many magnitudes and both signs to catch any lossy conversion.
  for (size_t i = 0; i < layer.rgb.size(); ++i) {
    const float magnitude =
        std::ldexp(1.0f + 0.37f * static_cast<float>(i % 7), static_cast<int>(i % 41) - 20);
    layer.rgb[i] = (i % 3 == 1 ? -1.0f : 1.0f) * magnitude * seed;
  }
  return layer;
}

void ExpectBitwiseEqual(const ImageLayer& expected, const ImageLayer& actual) {
  EXPECT_EQ(expected.name, actual.name);
  ASSERT_EQ(expected.width, actual.width);
  ASSERT_EQ(expected.height, actual.height);
  ASSERT_EQ(expected.rgb.size(), actual.rgb.size());
  for (size_t i = 0; i < expected.rgb.size(); ++i) {
    ASSERT_EQ(std::bit_cast<uint32_t>(expected.rgb[i]), std::bit_cast<uint32_t>(actual.rgb[i]))
        << expected.name << " index " << i << ": " << expected.rgb[i] << " vs " << actual.rgb[i];
  }
}

template <typename F>
void ExpectThrowsMentioning(F&& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "expected an exception mentioning '" << needle << "'";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(ImageIoTest, ExrRoundTripsLayersBitwise) {
  TempDir dir;
  ImageFile image;
  image.layers.push_back(MakeLayer("color", 7, 5, 1.0f));
  image.layers.push_back(MakeLayer("albedo", 7, 5, 0.5f));
  image.layers.push_back(MakeLayer("zeta.direct", 7, 5, -3.0f));
  // Special values that must survive too: denormal, max, -0, NaN payload, infinities.
  ImageLayer& extreme = image.layers.emplace_back(MakeLayer("extreme", 7, 5, 1.0f));
  extreme.rgb[0] = std::numeric_limits<float>::denorm_min();
  extreme.rgb[1] = std::numeric_limits<float>::max();
  extreme.rgb[2] = -0.0f;
  extreme.rgb[3] = std::numeric_limits<float>::lowest();
  extreme.rgb[4] = std::numeric_limits<float>::infinity();
  extreme.rgb[5] = std::numeric_limits<float>::quiet_NaN();
  extreme.rgb[6] = 1e-30f;

  const fs::path path = dir.path() / "nested" / "dir" / "out.exr";  // Parent dirs are created.
  WriteExr(path, image);
  const ImageFile back = ReadExr(path);

  // "color" first, then alphabetical: OpenEXR keeps channels sorted.
  ASSERT_EQ(back.layers.size(), 4u);
  ExpectBitwiseEqual(image.layers[0], back.layers[0]);
  ExpectBitwiseEqual(image.layers[1], back.layers[1]);
  ExpectBitwiseEqual(image.layers[3], back.layers[2]);
  ExpectBitwiseEqual(image.layers[2], back.layers[3]);
}

TEST(ImageIoTest, ExrUsesLayerDotComponentChannelNames) {
  TempDir dir;
  const fs::path path = dir.path() / "names.exr";
  ImageFile image;
  image.layers.push_back(MakeLayer("color", 2, 2, 1.0f));
  image.layers.push_back(MakeLayer("depth", 2, 2, 1.0f));
  WriteExr(path, image);
  // Channel names are stored as plain text in the header.
  const std::string bytes = test::ReadFileBytes(path);
  for (const char* name : {"color.R", "color.G", "color.B", "depth.R", "depth.G", "depth.B"}) {
    EXPECT_NE(bytes.find(name), std::string::npos) << name;
  }
}

TEST(ImageIoTest, ExrRoundTripsAttributes) {
  TempDir dir;
  const fs::path path = dir.path() / "attrs.exr";
  ImageFile image;
  image.layers.push_back(MakeLayer("color", 3, 2, 1.0f));
  image.attributes = {{"haze.job", "cloud_sweep"},
                      {"haze.spp", "1024"},
                      {"empty", ""},
                      {"utf8", "\xC2\xB5m \xE2\x86\x92 km"},
                      {"json", R"({"sigma_t": [1, 2.5, 3], "note": "a\nb"})"}};
  WriteExr(path, image);
  const ImageFile back = ReadExr(path);
  EXPECT_EQ(back.attributes, image.attributes);
}

TEST(ImageIoTest, ExrRefusesReservedAttributeNames) {
  TempDir dir;
  for (const char* name : {"channels", "compression", "dataWindow", "displayWindow", "lineOrder",
                           "pixelAspectRatio", "screenWindowCenter", "screenWindowWidth"}) {
    ImageFile image;
    image.layers.push_back(MakeLayer("color", 2, 2, 1.0f));
    image.attributes[name] = "x";
    EXPECT_THROW(WriteExr(dir.path() / "reserved.exr", image), std::invalid_argument) << name;
  }
  EXPECT_FALSE(fs::exists(dir.path() / "reserved.exr"));
  EXPECT_TRUE(dir.Entries().empty());
}

TEST(ImageIoTest, ExrRefusesMismatchedOrInvalidLayers) {
  TempDir dir;
  const fs::path path = dir.path() / "bad.exr";
  ImageFile mismatched;
  mismatched.layers.push_back(MakeLayer("color", 4, 4, 1.0f));
  mismatched.layers.push_back(MakeLayer("albedo", 4, 3, 1.0f));
  EXPECT_THROW(WriteExr(path, mismatched), std::invalid_argument);

  ImageFile wrong_length;
  wrong_length.layers.push_back(MakeLayer("color", 4, 4, 1.0f));
  wrong_length.layers[0].rgb.pop_back();
  EXPECT_THROW(WriteExr(path, wrong_length), std::invalid_argument);

  ImageFile duplicate;
  duplicate.layers.push_back(MakeLayer("color", 2, 2, 1.0f));
  duplicate.layers.push_back(MakeLayer("color", 2, 2, 1.0f));
  EXPECT_THROW(WriteExr(path, duplicate), std::invalid_argument);

  EXPECT_THROW(WriteExr(path, ImageFile{}), std::invalid_argument);
  EXPECT_FALSE(fs::exists(path));
}

TEST(ImageIoTest, ReadingMissingFileThrowsWithPath) {
  TempDir dir;
  const fs::path path = dir.path() / "does_not_exist.exr";
  ExpectThrowsMentioning([&] { ReadExr(path); }, path.string());
}

TEST(ImageIoTest, ReadingGarbageFileThrowsWithPath) {
  TempDir dir;
  const fs::path path = dir.path() / "garbage.exr";
  WriteTextAtomically(path, std::string(4096, '\x5a'));
  ExpectThrowsMentioning([&] { ReadExr(path); }, path.string());

  const fs::path empty = dir.path() / "empty.exr";
  WriteTextAtomically(empty, "");
  ExpectThrowsMentioning([&] { ReadExr(empty); }, empty.string());
}

TEST(ImageIoTest, ReadingTruncatedFileThrows) {
  TempDir dir;
  const fs::path path = dir.path() / "full.exr";
  ImageFile image;
  image.layers.push_back(MakeLayer("color", 64, 64, 1.0f));
  WriteExr(path, image);
  const std::string bytes = test::ReadFileBytes(path);
  const fs::path truncated = dir.path() / "truncated.exr";
  WriteTextAtomically(truncated, bytes.substr(0, bytes.size() * 2 / 3));
  ExpectThrowsMentioning([&] { ReadExr(truncated); }, truncated.string());
}

// Expected 8-bit value straight from the IEC 61966-2-1 definition, independent of the implementation.
int ExpectedSrgb8(double linear) {
  linear = std::clamp(linear, 0.0, 1.0);
  const double encoded = linear <= 0.0031308 ? 12.92 * linear : 1.055 * std::pow(linear, 1 / 2.4) - 0.055;
  return static_cast<int>(std::lround(encoded * 255.0));
}

struct DecodedPng {
  int width = 0, height = 0;
  std::vector<unsigned char> rgb;
  std::array<int, 3> At(int x, int y) const {
    const size_t i = 3 * (static_cast<size_t>(y) * width + x);
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
};

DecodedPng DecodePng(const fs::path& path) {
  const std::string bytes = test::ReadFileBytes(path);
  DecodedPng out;
  int channels = 0;
  unsigned char* data =
      stbi_load_from_memory(reinterpret_cast<const unsigned char*>(bytes.data()),
                            static_cast<int>(bytes.size()), &out.width, &out.height, &channels, 3);
  if (!data) throw std::runtime_error("stbi_load_from_memory failed");
  EXPECT_EQ(channels, 3);
  out.rgb.assign(data, data + 3 * static_cast<size_t>(out.width) * out.height);
  stbi_image_free(data);
  return out;
}

TEST(ImageIoTest, PngPreviewIsPiecewiseSrgb) {
  TempDir dir;
  // 4x2: row 0 holds gray ramps, row 1 holds clamping and non-finite cases; x varies per pixel.
  ImageLayer layer{"color", 4, 2, {}};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  layer.rgb = {0.0f,  0.0f, 0.0f,   1.0f, 1.0f, 1.0f, 0.5f, 0.5f, 0.5f, 0.0031308f, 0.2f,  0.8f,  //
               -1.0f, 7.0f, 0.001f, nan,  0.5f, 0.5f, 0.1f, inf,  0.1f, 0.18f,      0.18f, 0.18f};
  const fs::path path = dir.path() / "preview.png";
  WritePngPreview(path, layer);
  const DecodedPng png = DecodePng(path);
  ASSERT_EQ(png.width, 4);
  ASSERT_EQ(png.height, 2);

  EXPECT_EQ(png.At(0, 0), (std::array<int, 3>{0, 0, 0}));
  EXPECT_EQ(png.At(1, 0), (std::array<int, 3>{255, 255, 255}));
  EXPECT_EQ(png.At(2, 0)[0], 188);  // Gamma 2.2 would give 186.
  EXPECT_EQ(png.At(2, 0)[0], ExpectedSrgb8(0.5));
  EXPECT_EQ(png.At(3, 0)[0], ExpectedSrgb8(0.0031308));  // The linear/power breakpoint, about 10.
  EXPECT_EQ(png.At(3, 0)[1], ExpectedSrgb8(0.2));
  EXPECT_EQ(png.At(3, 0)[2], ExpectedSrgb8(0.8));
  EXPECT_EQ(png.At(0, 1), (std::array<int, 3>{0, 255, ExpectedSrgb8(0.001)}));  // Clamped; linear segment.
  EXPECT_EQ(png.At(1, 1), (std::array<int, 3>{255, 0, 255}));                   // NaN -> magenta.
  EXPECT_EQ(png.At(2, 1), (std::array<int, 3>{255, 0, 255}));                   // Inf -> magenta.
  EXPECT_EQ(png.At(3, 1)[1], ExpectedSrgb8(0.18));
}

TEST(ImageIoTest, PngExposurePlusOneDoubles) {
  TempDir dir;
  ImageLayer layer{"color", 2, 1, {0.1f, 0.25f, 0.4f, 0.001f, 0.3f, 0.6f}};
  WritePngPreview(dir.path() / "plus1.png", layer, 1.0);
  WritePngPreview(dir.path() / "minus2.png", layer, -2.0);
  const DecodedPng plus = DecodePng(dir.path() / "plus1.png");
  const DecodedPng minus = DecodePng(dir.path() / "minus2.png");
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(plus.rgb[i], ExpectedSrgb8(2.0 * layer.rgb[i])) << i;  // 0.6 * 2 clamps to 255.
    EXPECT_EQ(minus.rgb[i], ExpectedSrgb8(0.25 * layer.rgb[i])) << i;
  }
  EXPECT_EQ(plus.rgb[5], 255);
}

TEST(ImageIoTest, PngRefusesInvalidLayer) {
  TempDir dir;
  ImageLayer layer{"color", 2, 2, std::vector<float>(11)};
  EXPECT_THROW(WritePngPreview(dir.path() / "bad.png", layer), std::invalid_argument);
  EXPECT_TRUE(dir.Entries().empty());
}

TEST(AtomicFileTest, WritesTextAndLeavesNoTempFiles) {
  TempDir dir;
  const fs::path path = dir.path() / "a" / "b" / "out.txt";
  WriteTextAtomically(path, "first");
  WriteTextAtomically(path, std::string("second\0with nul", 15));
  EXPECT_EQ(test::ReadFileBytes(path), std::string("second\0with nul", 15));
  ImageFile image;
  image.layers.push_back(MakeLayer("color", 3, 3, 1.0f));
  WriteExr(dir.path() / "a" / "img.exr", image);
  WritePngPreview(dir.path() / "a" / "img.png", image.layers[0]);

  std::vector<std::string> files;
  for (const fs::path& entry : dir.Entries()) {
    if (fs::is_regular_file(entry)) files.push_back(entry.filename().string());
  }
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"img.exr", "img.png", "out.txt"}));
}

TEST(AtomicFileTest, ThrowingWriterKeepsOldFileAndRemovesTemp) {
  TempDir dir;
  const fs::path path = dir.path() / "keep.txt";
  WriteTextAtomically(path, "old contents");
  fs::path seen_tmp;
  EXPECT_THROW(WriteFileAtomically(path,
                                   [&](const fs::path& tmp) {
                                     seen_tmp = tmp;
                                     std::ofstream(tmp) << "half-writ";
                                     throw std::runtime_error("interrupted");
                                   }),
               std::runtime_error);
  EXPECT_EQ(test::ReadFileBytes(path), "old contents");
  EXPECT_EQ(seen_tmp.parent_path(), path.parent_path());  // Same directory: rename stays atomic.
  EXPECT_NE(seen_tmp, path);
  EXPECT_FALSE(fs::exists(seen_tmp));
  EXPECT_EQ(dir.Entries(), std::vector<fs::path>{path});
}

TEST(AtomicFileTest, TempNamesAreUnique) {
  TempDir dir;
  const fs::path path = dir.path() / "x.bin";
  fs::path first, second;
  WriteFileAtomically(path, [&](const fs::path& tmp) {
    first = tmp;
    std::ofstream(tmp) << "1";
  });
  WriteFileAtomically(path, [&](const fs::path& tmp) {
    second = tmp;
    std::ofstream(tmp) << "2";
  });
  EXPECT_NE(first, second);
  EXPECT_EQ(test::ReadFileBytes(path), "2");
}

TEST(AtomicFileTest, WriterThatCreatesNothingFailsCleanly) {
  TempDir dir;
  const fs::path path = dir.path() / "never.txt";
  // rename of a missing temp file must surface as an error, not as a silently missing output.
  EXPECT_THROW(WriteFileAtomically(path, [](const fs::path&) {}), fs::filesystem_error);
  EXPECT_FALSE(fs::exists(path));
}

}  // namespace
}  // namespace haze
