#include "engine/film/exact_sum.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <stdexcept>
#include <string>

namespace haze {

namespace {

constexpr int kBinBits = 32;
constexpr uint64_t kPartMask = 0xffffffffu;

// Grid position 0 is the weight of the lowest bit a term can have: 2^-149
// for a float (its smallest denormal), 2^-298 for its square.
constexpr int kValueBase = -149;
constexpr int kSquareBase = -298;

int Base(ExactSums::Of of) { return of == ExactSums::Of::kValues ? kValueBase : kSquareBase; }
// The highest bin a part can reach (values: 24-bit significand at position
// <= 253; squares: 48 bits at <= 506).
int32_t MaxBin(ExactSums::Of of) { return of == ExactSums::Of::kValues ? (253 + 24) / 32 : (506 + 48) / 32; }

}  // namespace

ExactSums::ExactSums(size_t size, Of of) : of_(of), top_(size, kEmpty), bins_(size * kBins, 0) {}

void ExactSums::Clear() {
  std::fill(top_.begin(), top_.end(), kEmpty);
  std::fill(bins_.begin(), bins_.end(), 0);
}

void ExactSums::Raise(size_t i, int32_t top) {
  int64_t* b = &bins_[i * kBins];
  const int32_t old = top_[i];
  top_[i] = top;
  if (old == kEmpty || top - old >= kBins) {
    std::fill(b, b + kBins, 0);
    return;
  }
  const int d = top - old;
  for (int k = kBins - 1; k >= d; --k) b[k] = b[k - d];
  for (int k = 0; k < d; ++k) b[k] = 0;
}

void ExactSums::Deposit(size_t i, float x) {
  const uint32_t bits = std::bit_cast<uint32_t>(x);
  const bool negative = (bits >> 31) != 0;
  const uint32_t exponent = (bits >> 23) & 0xffu;
  const uint64_t significand = (bits & 0x7fffffu) | (exponent ? (1u << 23) : 0u);
  const int lsb = int(std::max<uint32_t>(exponent, 1u)) - 1;  // grid position of the last bit

  // The term as integer parts of 32 bits at grid bins first, first + 1, ...
  uint64_t part[3];
  int first;
  if (of_ == Of::kValues) {
    first = lsb / kBinBits;
    const uint64_t wide = significand << (lsb % kBinBits);  // < 2^55
    part[0] = wide & kPartMask;
    part[1] = wide >> kBinBits;
    part[2] = 0;
  } else {
    const int q = 2 * lsb;
    first = q / kBinBits;
    // square * 2^shift < 2^79, cut into 32-bit parts without a 128-bit type
    const uint64_t square = significand * significand;  // < 2^48
    const int shift = q % kBinBits;
    part[0] = (square << shift) & kPartMask;
    part[1] = (square >> (kBinBits - shift)) & kPartMask;
    part[2] = shift ? square >> (2 * kBinBits - shift) : 0;
  }
  const int highest = part[2] ? 2 : (part[1] ? 1 : 0);
  const int32_t top = first + highest;
  if (top_[i] == kEmpty || top > top_[i]) Raise(i, top);
  int64_t* b = &bins_[i * kBins];
  const bool subtract = negative && of_ == Of::kValues;
  for (int j = 0; j <= highest; ++j) {
    const int k = top_[i] - (first + j);
    if (k >= kBins) continue;  // below the window: dropped, whatever the order
    b[k] += subtract ? -int64_t(part[j]) : int64_t(part[j]);
  }
}

void ExactSums::Merge(const ExactSums& other) {
  if (other.size() != size() || other.of_ != of_)
    throw std::invalid_argument("cannot merge exact sums of different sizes or kinds");
  for (size_t i = 0; i < size(); ++i) {
    const int32_t theirs = other.top_[i];
    if (theirs == kEmpty) continue;
    if (top_[i] == kEmpty || theirs > top_[i]) Raise(i, theirs);
    const int d = top_[i] - theirs;  // their bin k is our bin k + d
    int64_t* b = &bins_[i * kBins];
    const int64_t* o = &other.bins_[i * kBins];
    for (int k = 0; k + d < kBins; ++k) b[k + d] += o[k];
  }
}

double ExactSums::Value(size_t i) const {
  if (top_[i] == kEmpty) return 0.0;
  // long double holds an int64 exactly; the three scaled bins then round
  // together, once more on the way to double. Deterministic: the bins are.
  long double sum = 0;
  const int64_t* b = &bins_[i * kBins];
  for (int k = kBins - 1; k >= 0; --k)
    sum += std::ldexp(static_cast<long double>(b[k]), kBinBits * (top_[i] - k) + Base(of_));
  return double(sum);
}

void ExactSums::Restore(std::vector<int32_t> tops, std::vector<int64_t> bins) {
  if (bins.size() != tops.size() * kBins)
    throw std::invalid_argument("exact sums: " + std::to_string(bins.size()) + " bins for " +
                                std::to_string(tops.size()) + " accumulators");
  const int32_t max_bin = MaxBin(of_);
  for (size_t i = 0; i < tops.size(); ++i) {
    const bool empty = tops[i] == kEmpty;
    if (!empty && (tops[i] < 0 || tops[i] > max_bin))
      throw std::invalid_argument("exact sums: top bin " + std::to_string(tops[i]) + " is off the grid");
    if (empty && std::any_of(&bins[i * kBins], &bins[i * kBins] + kBins, [](int64_t v) { return v != 0; }))
      throw std::invalid_argument("exact sums: an empty accumulator holds bins");
  }
  top_ = std::move(tops);
  bins_ = std::move(bins);
}

}  // namespace haze
