#include "engine/film/exact_sum.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <stdexcept>
#include <string>

namespace haze {

namespace {

constexpr int kBinBits = 32;
constexpr int kBase = -1074;  // weight of grid position 0: a double's last denormal bit
constexpr int32_t kMaxBin = (2045 + 53) / kBinBits;  // the highest bin a part can reach

}  // namespace

void ExactSums::Raise(Cell& c, int32_t top) {
  const int32_t old = c.top;
  c.top = top;
  if (old == kEmpty || top - old >= kBins) {
    std::fill(c.bin, c.bin + kBins, 0);
    return;
  }
  const int d = top - old;
  for (int k = kBins - 1; k >= d; --k) c.bin[k] = c.bin[k - d];
  for (int k = 0; k < d; ++k) c.bin[k] = 0;
}

void ExactSums::Merge(const ExactSums& other) {
  if (other.size() != size()) throw std::invalid_argument("cannot merge exact sums of different sizes");
  for (size_t i = 0; i < size(); ++i) {
    const Cell& o = other.cells_[i];
    if (o.top == kEmpty) continue;
    Cell& c = cells_[i];
    if (o.top > c.top) Raise(c, o.top);
    const int d = c.top - o.top;  // their bin k is our bin k + d
    for (int k = 0; k + d < kBins; ++k) c.bin[k + d] += o.bin[k];
  }
}

double ExactSums::CellValue(const Cell& c) {
  if (c.top == kEmpty) return 0.0;
  // long double holds an int64 exactly; the three scaled bins then round
  // together, once more on the way to double. Deterministic: the bins are.
  long double sum = 0;
  for (int k = kBins - 1; k >= 0; --k)
    sum += std::ldexp(static_cast<long double>(c.bin[k]), kBinBits * (c.top - k) + kBase);
  return double(sum);
}

double ExactSums::Value(size_t i) const { return CellValue(cells_[i]); }

double ExactSums::ValueWithTerm(size_t i, double extra) const {
  if (extra == 0.0) return CellValue(cells_[i]);
  Cell c = cells_[i];
  AddTo(c, extra);
  return CellValue(c);
}

bool ExactSums::operator==(const ExactSums& o) const {
  if (size() != o.size()) return false;
  for (size_t i = 0; i < size(); ++i) {
    const Cell &a = cells_[i], &b = o.cells_[i];
    if (a.top != b.top || !std::equal(a.bin, a.bin + kBins, b.bin)) return false;
  }
  return true;
}

std::vector<int32_t> ExactSums::tops() const {
  std::vector<int32_t> out(size());
  for (size_t i = 0; i < size(); ++i) out[i] = cells_[i].top;
  return out;
}

std::vector<int64_t> ExactSums::bins() const {
  std::vector<int64_t> out(size() * kBins);
  for (size_t i = 0; i < size(); ++i) std::copy(cells_[i].bin, cells_[i].bin + kBins, &out[i * kBins]);
  return out;
}

void ExactSums::Restore(const std::vector<int32_t>& tops, const std::vector<int64_t>& bins) {
  if (bins.size() != tops.size() * kBins)
    throw std::invalid_argument("exact sums: " + std::to_string(bins.size()) + " bins for " +
                                std::to_string(tops.size()) + " accumulators");
  std::vector<Cell> cells(tops.size());
  for (size_t i = 0; i < tops.size(); ++i) {
    const bool empty = tops[i] == kEmpty;
    if (!empty && (tops[i] < 0 || tops[i] > kMaxBin))
      throw std::invalid_argument("exact sums: top bin " + std::to_string(tops[i]) + " is off the grid");
    if (empty && std::any_of(&bins[i * kBins], &bins[i * kBins] + kBins, [](int64_t v) { return v != 0; }))
      throw std::invalid_argument("exact sums: an empty accumulator holds bins");
    cells[i].top = tops[i];
    std::copy(&bins[i * kBins], &bins[i * kBins] + kBins, cells[i].bin);
  }
  cells_ = std::move(cells);
}

}  // namespace haze
