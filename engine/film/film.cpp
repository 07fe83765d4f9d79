#include "engine/film/film.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <utility>

namespace haze {

namespace {

// An extra layer's name becomes EXR channels "<name>.R/G/B" and a key of
// metrics and reports: it must not pass for a fixed layer of any layout
// ("order.*" whatever the bucket count), nor need quoting anywhere.
void CheckExtraLayerName(const std::string& name) {
  if (name.empty()) throw std::invalid_argument("film extra layer name is empty");
  for (const char c : name)
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' || c == '_'))
      throw std::invalid_argument("film extra layer \"" + name +
                                  "\": only a-z, 0-9, '.' and '_' are allowed");
  if (name == "color" || name == "ms" || name == "variance" || name.rfind("order.", 0) == 0)
    throw std::invalid_argument("film extra layer \"" + name +
                                "\" is reserved (color, ms, variance and order.* are fixed layers)");
}

}  // namespace

FilmLayout::FilmLayout(int width, int height, int order_buckets, bool ms_layer,
                       std::vector<std::string> extra_layers)
    : width_(width),
      height_(height),
      order_buckets_(order_buckets),
      ms_layer_(ms_layer),
      extra_layers_(std::move(extra_layers)) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("film size must be positive");
  if (order_buckets < 1) throw std::invalid_argument("order_buckets must be >= 1");
  std::set<std::string> seen;
  for (const std::string& name : extra_layers_) {
    CheckExtraLayerName(name);
    if (!seen.insert(name).second)
      throw std::invalid_argument("film extra layer \"" + name + "\" is listed twice");
  }
}

std::string FilmLayout::LayerName(int layer) const {
  if (layer < 0 || layer >= num_layers())
    throw std::out_of_range("film layer " + std::to_string(layer) + " of " + std::to_string(num_layers()));
  if (layer == kColorLayer) return "color";
  if (layer == MsLayer()) return "ms";
  if (layer >= ExtraLayer(0)) return extra_layers_[size_t(layer - ExtraLayer(0))];
  const int order = layer - 1;
  if (order < order_buckets_) return "order." + std::to_string(order);
  return "order." + std::to_string(order_buckets_) + "plus";
}

std::string FilmLayout::Describe() const {
  std::string s = std::to_string(width_) + "x" + std::to_string(height_) + ", " +
                  std::to_string(order_buckets_) + " order buckets" + (ms_layer_ ? ", ms" : "");
  if (!extra_layers_.empty()) {
    s += ", extras [";
    for (size_t k = 0; k < extra_layers_.size(); ++k) s += (k ? ", " : "") + extra_layers_[k];
    s += "]";
  }
  return s;
}

PassImage::PassImage(const FilmLayout& layout)
    : layout_(layout),
      values_(size_t(layout.num_layers()) * size_t(layout.num_pixels()) * 3, 0.0f),
      discarded_(size_t(layout.num_pixels()), 0) {}

void PassImage::Clear() {
  std::fill(values_.begin(), values_.end(), 0.0f);
  std::fill(discarded_.begin(), discarded_.end(), 0u);
}

int64_t PassImage::Discarded() const {
  int64_t n = 0;
  for (uint32_t d : discarded_) n += d;
  return n;
}

Film::Film(const FilmLayout& layout, int64_t block)
    : layout_(layout),
      sum_(size_t(layout.num_layers()) * size_t(layout.num_pixels()) * 3),
      sum_sq_(sum_.size()),
      block_(block) {
  if (block < 1) throw std::invalid_argument("film accumulation block must be >= 1");
  if (block > 1) open_sum_.assign(sum_.size(), 0.0), open_sq_.assign(sum_.size(), 0.0);
}

void Film::AddPass(const PassImage& pass, int64_t global_pass) {
  if (global_pass < 0) throw std::invalid_argument("negative global pass index");
  const size_t n = sum_.size();
  const float* v = pass.Layer(0);
  int64_t overflowed = 0;  // finite contributions whose float pixel sum overflowed
  if (block_ == 1) {
    for (size_t i = 0; i < n; ++i) {
      const double x = v[i];
      if (x == 0.0) continue;
      if (!std::isfinite(x)) {
        ++overflowed;
        continue;
      }
      sum_.Add(i, x);
      sum_sq_.Add(i, x * x);  // exact: a float's square fits a double
    }
  } else {
    if (global_pass / block_ != open_block_) {
      CloseBlock();
      open_block_ = global_pass / block_;
    }
    double* sum = open_sum_.data();
    double* sq = open_sq_.data();
    for (size_t i = 0; i < n; ++i) {  // branch-free, so it vectorises
      const bool finite = std::isfinite(v[i]);
      const double x = finite ? double(v[i]) : 0.0;
      overflowed += !finite;
      sum[i] += x;
      sq[i] += x * x;
    }
  }
  discarded_ += pass.Discarded() + overflowed;
  ++passes_;
}

void Film::CloseBlock() {
  if (block_ == 1 || open_block_ < 0) return;
  for (size_t i = 0; i < sum_.size(); ++i) {
    sum_.Add(i, open_sum_[i]);
    sum_sq_.Add(i, open_sq_[i]);
  }
  std::fill(open_sum_.begin(), open_sum_.end(), 0.0);
  std::fill(open_sq_.begin(), open_sq_.end(), 0.0);
  open_block_ = -1;
}

Film Film::Closed() const {
  Film f = *this;
  f.CloseBlock();
  return f;
}

void Film::Merge(const Film& other) {
  if (!(other.layout_ == layout_))
    throw std::invalid_argument("cannot merge films of different layouts: " + layout_.Describe() + " and " +
                                other.layout_.Describe());
  CloseBlock();
  sum_.Merge(other.sum_);
  sum_sq_.Merge(other.sum_sq_);
  if (other.block_ > 1 && other.open_block_ >= 0)
    for (size_t i = 0; i < sum_.size(); ++i) {
      sum_.Add(i, other.open_sum_[i]);
      sum_sq_.Add(i, other.open_sq_[i]);
    }
  passes_ += other.passes_;
  discarded_ += other.discarded_;
}

Film Film::FromState(const FilmLayout& layout, int64_t passes, int64_t discarded, ExactSums sums,
                     ExactSums squares) {
  Film film(layout);
  if (sums.size() != film.sum_.size() || squares.size() != film.sum_sq_.size())
    throw std::invalid_argument("film state does not fit its layout");
  if (passes < 0 || discarded < 0) throw std::invalid_argument("film state: negative pass or discard count");
  film.passes_ = passes;
  film.discarded_ = discarded;
  film.sum_ = std::move(sums);
  film.sum_sq_ = std::move(squares);
  return film;
}

bool Film::SameState(const Film& other) const {
  const Film a = Closed(), b = other.Closed();
  return layout_ == other.layout_ && passes_ == other.passes_ && discarded_ == other.discarded_ &&
         a.sum_ == b.sum_ && a.sum_sq_ == b.sum_sq_;
}

RGB Film::Mean(int layer, int pixel) const {
  if (passes_ == 0) return RGB(0);
  const size_t base = (size_t(layer) * size_t(layout_.num_pixels()) + size_t(pixel)) * 3;
  return RGB(Sum(base), Sum(base + 1), Sum(base + 2)) / double(passes_);
}

RGB Film::VarianceOfMean(int layer, int pixel) const {
  if (passes_ < 2) return RGB(0);
  const double n = double(passes_);
  const size_t base = (size_t(layer) * size_t(layout_.num_pixels()) + size_t(pixel)) * 3;
  RGB out;
  for (int c = 0; c < 3; ++c) {
    const double mean = Sum(base + size_t(c)) / n;
    const double sample_var = std::max(0.0, (SumSq(base + size_t(c)) - n * mean * mean) / (n - 1.0));
    out[c] = sample_var / n;
  }
  return out;
}

ImageLayer Film::MeanLayer(int layer) const {
  ImageLayer out;
  out.name = layout_.LayerName(layer);
  out.width = layout_.width();
  out.height = layout_.height();
  out.rgb.resize(size_t(layout_.num_pixels()) * 3);
  for (int p = 0; p < layout_.num_pixels(); ++p) {
    const RGB m = Mean(layer, p);
    for (int c = 0; c < 3; ++c) out.rgb[size_t(p) * 3 + size_t(c)] = float(m[c]);
  }
  return out;
}

std::vector<ImageLayer> Film::ToImageLayers() const {
  std::vector<ImageLayer> layers;
  for (int l = 0; l < layout_.num_layers(); ++l) layers.push_back(MeanLayer(l));
  ImageLayer var;
  var.name = "variance";
  var.width = layout_.width();
  var.height = layout_.height();
  var.rgb.resize(size_t(layout_.num_pixels()) * 3);
  for (int p = 0; p < layout_.num_pixels(); ++p) {
    const RGB v = VarianceOfMean(kColorLayer, p);
    for (int c = 0; c < 3; ++c) var.rgb[size_t(p) * 3 + size_t(c)] = float(v[c]);
  }
  layers.push_back(std::move(var));
  return layers;
}

}  // namespace haze
