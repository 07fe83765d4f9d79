// Film: per pixel and per layer, the sum and sum of squares of the per-pass
// pixel estimates, and the number of passes accumulated.
//
// The sums are exact (exact_sum.h): the film of a set of passes is the same
// bits however the passes were grouped, so shards merge bitwise into the
// film of the unsplit job. For speed, passes are first summed in double
// within blocks of `block` consecutive global pass indices (aligned: block b
// holds passes [b B, (b + 1) B)), and each block's sums enter the exact sums
// once; a shard boundary on a block boundary then changes nothing
// (shard_plan.h aligns them). B = 1 makes every pass exact on its own.
//
// One pass contributes one estimate per pixel (a camera sample, the splats
// of that pass's light paths, or both), so the variance of the mean follows
// from passes alone and works the same for gathering and splatting methods.
//
// Layers, in this order: "color"; "order.0" ... "order.<N-1>" and
// "order.<N>plus" — contributions split by the number of volume scattering
// events on the path; for integrators that use multiple-scattering tables,
// "ms": the table part, which mixes all orders >= m and so belongs to no
// order layer; then the integrator's extra layers (IntegratorEntry::
// extra_layers, e.g. "upbp.bpt"): named debug views such as one estimator's
// share after MIS. The order layers and "ms" partition color; the extras
// overlap them and are left out of any such sum.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/core/rgb.h"
#include "engine/film/exact_sum.h"
#include "engine/film/image_io.h"

namespace haze {

/// Layer indices: kColorLayer, then one per scattering order bucket, "ms", extras.
inline constexpr int kColorLayer = 0;

class FilmLayout {
 public:
  FilmLayout() = default;
  /// Throws std::invalid_argument for a bad size or bucket count, or an extra
  /// layer name that is empty, not [a-z0-9._]+, repeated, or one of "color",
  /// "ms", "variance", "order.*" (names of the fixed layers of any layout).
  FilmLayout(int width, int height, int order_buckets, bool ms_layer = false,
             std::vector<std::string> extra_layers = {});

  int width() const { return width_; }
  int height() const { return height_; }
  int num_pixels() const { return width_ * height_; }
  /// N: orders 0..N-1 get their own layer, orders >= N share "order.Nplus".
  int order_buckets() const { return order_buckets_; }
  int num_layers() const { return ExtraLayer(0) + num_extra_layers(); }
  int OrderLayer(int order) const { return 1 + (order < order_buckets_ ? order : order_buckets_); }
  /// The "ms" layer after the order layers, or -1 without one.
  bool has_ms_layer() const { return ms_layer_; }
  int MsLayer() const { return ms_layer_ ? 2 + order_buckets_ : -1; }
  /// Extra layers come last: layers [0, num_layers() - num_extra_layers())
  /// are color and the parts that sum to it.
  int num_extra_layers() const { return int(extra_layers_.size()); }
  int ExtraLayer(int k) const { return 2 + order_buckets_ + (ms_layer_ ? 1 : 0) + k; }
  const std::vector<std::string>& extra_layers() const { return extra_layers_; }
  /// Throws std::out_of_range outside [0, num_layers()).
  std::string LayerName(int layer) const;
  /// "16x12, 3 order buckets, ms, extras [a, b]": for error messages.
  std::string Describe() const;

  bool operator==(const FilmLayout&) const = default;

 private:
  int width_ = 0, height_ = 0, order_buckets_ = 3;
  bool ms_layer_ = false;
  std::vector<std::string> extra_layers_;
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
  void AddContribution(int pixel, int order, const RGB& value) { AddContribution(pixel, order, value, -1); }
  /// As above, and also to extra layer k = `extra` (< num_extra_layers();
  /// < 0: none). A non-finite value is counted once, added nowhere.
  void AddContribution(int pixel, int order, const RGB& value, int extra) {
    if (!value.IsFinite()) {
      ++discarded_[size_t(pixel)];
      return;
    }
    Add(pixel, kColorLayer, value);
    Add(pixel, layout_.OrderLayer(order), value);
    if (extra >= 0) Add(pixel, layout_.ExtraLayer(extra), value);
  }
  /// Adds a multiple-scattering table contribution (to "ms" and color;
  /// the layout must have the ms layer). Non-finite values as above.
  void AddTableContribution(int pixel, const RGB& value) { AddTableContribution(pixel, value, -1); }
  /// As above, and also to extra layer k = `extra` (< 0: none).
  void AddTableContribution(int pixel, const RGB& value, int extra) {
    if (!value.IsFinite()) {
      ++discarded_[size_t(pixel)];
      return;
    }
    Add(pixel, kColorLayer, value);
    Add(pixel, layout_.MsLayer(), value);
    if (extra >= 0) Add(pixel, layout_.ExtraLayer(extra), value);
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
  explicit Film(const FilmLayout& layout, int64_t block = 1);

  const FilmLayout& layout() const { return layout_; }
  int64_t passes() const { return passes_; }

  /// Adds the pass of global index `global_pass`. Passes of one block come
  /// in index order (the pipeline's accumulate node keeps pass order); with
  /// block 1 any order gives the same film.
  void AddPass(const PassImage& pass, int64_t global_pass);
  /// Adds passes 0, 1, 2, ... in call order (tests, block 1).
  void AddPass(const PassImage& pass) { AddPass(pass, passes_); }
  /// Adds another film's passes (shard merge): the result reads bitwise as
  /// the film that accumulated both sets of passes itself. Closes the open
  /// blocks of both, so add no further pass of those blocks afterwards.
  /// Throws std::invalid_argument when the layouts differ (extras included).
  void Merge(const Film& other);

  /// The exact state with the open block entered, for film files (film_file.h).
  Film Closed() const;
  const ExactSums& sums() const { return sum_; }
  const ExactSums& squares() const { return sum_sq_; }
  /// A (closed) film from a stored state; throws std::invalid_argument when
  /// the sums do not fit the layout.
  static Film FromState(const FilmLayout& layout, int64_t passes, int64_t discarded, ExactSums sums,
                        ExactSums squares);
  /// Same layout, passes, discarded count and sums (open blocks entered), bit for bit.
  bool SameState(const Film& other) const;

  /// Non-finite contributions the passes discarded (see PassImage).
  int64_t discarded() const { return discarded_; }

  RGB Mean(int layer, int pixel) const;
  /// Estimated variance of the pixel mean (sample variance over passes / passes).
  RGB VarianceOfMean(int layer, int pixel) const;

  /// Image layers for output: every layer's mean (extras included, by name),
  /// plus "variance" (of the color mean).
  std::vector<ImageLayer> ToImageLayers() const;
  ImageLayer MeanLayer(int layer) const;

 private:
  FilmLayout layout_;
  int64_t passes_ = 0;
  int64_t discarded_ = 0;
  void CloseBlock();
  double Sum(size_t i) const { return block_ > 1 ? sum_.ValueWithTerm(i, open_sum_[i]) : sum_.Value(i); }
  double SumSq(size_t i) const {
    return block_ > 1 ? sum_sq_.ValueWithTerm(i, open_sq_[i]) : sum_sq_.Value(i);
  }

  ExactSums sum_, sum_sq_;  // [layer][pixel][channel]
  int64_t block_ = 1;
  int64_t open_block_ = -1;                 // the block open_sum_/open_sq_ hold, -1: none
  std::vector<double> open_sum_, open_sq_;  // block > 1: the open block's double sums
};

}  // namespace haze
