// Film: per pixel and per layer, the sum and sum of squares of the per-pass
// pixel estimates, and the number of passes accumulated.
//
// The sums are exact (exact_sum.h): the film of a set of passes is the same
// bits however the passes were grouped, so shards merge bitwise into the
// film of the unsplit job.
//
// One pass contributes one estimate per pixel (a camera sample, the splats
// of that pass's light paths, or both), so the variance of the mean follows
// from passes alone and works the same for gathering and splatting methods.
//
// Layers: "color", then "order.0" ... "order.<N-1>" and "order.<N>plus" —
// contributions split by the number of volume scattering events on the path —
// and, for integrators that use multiple-scattering tables, "ms": the table
// part, which mixes all orders >= m and so belongs to no order layer.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/core/rgb.h"
#include "engine/film/exact_sum.h"
#include "engine/film/image_io.h"

namespace haze {

/// Layer indices: kColorLayer, then one per scattering order bucket.
inline constexpr int kColorLayer = 0;

class FilmLayout {
 public:
  FilmLayout() = default;
  FilmLayout(int width, int height, int order_buckets, bool ms_layer = false);

  int width() const { return width_; }
  int height() const { return height_; }
  int num_pixels() const { return width_ * height_; }
  /// N: orders 0..N-1 get their own layer, orders >= N share "order.Nplus".
  int order_buckets() const { return order_buckets_; }
  int num_layers() const { return 2 + order_buckets_ + (ms_layer_ ? 1 : 0); }
  int OrderLayer(int order) const { return 1 + (order < order_buckets_ ? order : order_buckets_); }
  /// The "ms" layer after the order layers, or -1 without one.
  bool has_ms_layer() const { return ms_layer_; }
  int MsLayer() const { return ms_layer_ ? 2 + order_buckets_ : -1; }
  std::string LayerName(int layer) const;

 private:
  int width_ = 0, height_ = 0, order_buckets_ = 3;
  bool ms_layer_ = false;
};

/// One pass's per-pixel estimates for every layer (float: values, not sums).
class PassImage {
 public:
  explicit PassImage(const FilmLayout& layout);
  const FilmLayout& layout() const { return layout_; }
  void Clear();
  /// Adds a path contribution of the given scattering order at a pixel
  /// (to its order layer and to color). A NaN or infinite contribution is
  /// not added but counted (per pixel, so tiles stay race-free): the job
  /// reports how many it discarded, never silently.
  void AddContribution(int pixel, int order, const RGB& value) {
    if (!value.IsFinite()) {
      ++discarded_[size_t(pixel)];
      return;
    }
    Add(pixel, kColorLayer, value);
    Add(pixel, layout_.OrderLayer(order), value);
  }
  /// Adds a multiple-scattering table contribution (to "ms" and color;
  /// the layout must have the ms layer). Non-finite values as above.
  void AddTableContribution(int pixel, const RGB& value) {
    if (!value.IsFinite()) {
      ++discarded_[size_t(pixel)];
      return;
    }
    Add(pixel, kColorLayer, value);
    Add(pixel, layout_.MsLayer(), value);
  }
  /// Non-finite contributions discarded in this pass.
  int64_t Discarded() const;
  void Add(int pixel, int layer, const RGB& value) {
    float* v = &values_[(size_t(layer) * size_t(layout_.num_pixels()) + size_t(pixel)) * 3];
    v[0] += float(value.r);
    v[1] += float(value.g);
    v[2] += float(value.b);
  }
  const float* Layer(int layer) const { return &values_[size_t(layer) * size_t(layout_.num_pixels()) * 3]; }

 private:
  FilmLayout layout_;
  std::vector<float> values_;
  std::vector<uint32_t> discarded_;  // per pixel
};

class Film {
 public:
  Film() = default;
  explicit Film(const FilmLayout& layout);

  const FilmLayout& layout() const { return layout_; }
  int64_t passes() const { return passes_; }

  /// Adds one pass. The sums are exact, so the order of calls does not
  /// change the result (the pipeline keeps pass order all the same).
  void AddPass(const PassImage& pass);
  /// Adds another film's passes (shard merge): the result is bitwise the film
  /// that accumulated both sets of passes itself.
  void Merge(const Film& other);

  /// The exact state, for film files (film_file.h).
  const ExactSums& sums() const { return sum_; }
  const ExactSums& squares() const { return sum_sq_; }
  /// A film from a stored state; throws std::invalid_argument when the sums
  /// do not fit the layout.
  static Film FromState(const FilmLayout& layout, int64_t passes, int64_t discarded, ExactSums sums,
                        ExactSums squares);
  /// Same layout, passes, discarded count and sums, bit for bit.
  bool SameState(const Film& other) const;

  /// Non-finite contributions the passes discarded (see PassImage).
  int64_t discarded() const { return discarded_; }

  RGB Mean(int layer, int pixel) const;
  /// Estimated variance of the pixel mean (sample variance over passes / passes).
  RGB VarianceOfMean(int layer, int pixel) const;

  /// Image layers for output: every layer's mean, plus "variance" (of the color mean).
  std::vector<ImageLayer> ToImageLayers() const;
  ImageLayer MeanLayer(int layer) const;

 private:
  FilmLayout layout_;
  int64_t passes_ = 0;
  int64_t discarded_ = 0;
  ExactSums sum_, sum_sq_;  // [layer][pixel][channel]
};

}  // namespace haze
