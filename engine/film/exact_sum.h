// Order-independent sums of doubles, for films that must merge bitwise
// (ARCHITECTURE.md, "Determinism"; docs/sharding.md).
//
// A double running sum depends on the order and grouping of its terms, so a
// film summed as passes 0..n-1 and one merged from shards [0, k) + [k, n)
// differ in the last bits, and the variance layer (a difference of two large
// sums) in more. Here every term is cut, on a grid of binary exponents fixed
// once for all (bins of 32 bits from 2^-1074, a double's last denormal bit),
// into 32-bit integer parts, and parts add as 64-bit integers: integer
// addition is associative, so the sum is a function of the set of terms
// alone, whatever the order, the threads or the shard split.
//
// Each accumulator keeps the kBins grid bins ending at the highest bin any
// term has reached (its "top"); parts below that window are dropped. Which
// parts survive depends only on the final top, so dropping is order-free as
// well. With 3 bins the window reaches at least 64 bits below the largest
// term's leading bit: each term loses at most its bits below 2^-64 of the
// largest term, where a double running sum rounds at 2^-53 of the running
// sum on every addition. A bin gains less than 2^32 per term, so 2^31 terms
// cannot overflow it. Non-finite terms are the caller's to refuse.
#pragma once

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace haze {

class ExactSums {
 public:
  static constexpr int kBins = 3;
  static constexpr int32_t kEmpty = INT32_MIN;  // the top of an accumulator with no term

  ExactSums() = default;
  explicit ExactSums(size_t size) : cells_(size) {}

  size_t size() const { return cells_.size(); }

  /// Adds term x (finite) to accumulator i.
  void Add(size_t i, double x) {
    if (x != 0.0) AddTo(cells_[i], x);
  }
  /// Adds every accumulator of `other` (same size).
  void Merge(const ExactSums& other);
  /// The sum of accumulator i, rounded once to double; WithTerm: as if term
  /// `extra` had been added too (the state is not changed).
  double Value(size_t i) const;
  double ValueWithTerm(size_t i, double extra) const;
  void Clear() { std::fill(cells_.begin(), cells_.end(), Cell{}); }

  /// Raw state, for film files: per accumulator its top bin (kEmpty when no
  /// term was added) and kBins bins, highest first.
  std::vector<int32_t> tops() const;
  std::vector<int64_t> bins() const;
  /// Restores a state taken from tops()/bins(); throws std::invalid_argument
  /// when the arrays do not fit each other or a top is off the grid.
  void Restore(const std::vector<int32_t>& tops, const std::vector<int64_t>& bins);

  bool operator==(const ExactSums& o) const;

 private:
  struct Cell {
    int64_t bin[kBins] = {0, 0, 0};  // bin[k]: grid bin top - k
    int32_t top = kEmpty;
  };

  // Inline: the film calls it for every value of every pass or block.
  static void AddTo(Cell& c, double x) {
    const uint64_t bits = std::bit_cast<uint64_t>(x);
    const uint32_t exponent = uint32_t(bits >> 52) & 0x7ffu;
    const uint64_t significand = (bits & ((uint64_t(1) << 52) - 1)) | (uint64_t(exponent != 0) << 52);
    const int lsb = int(exponent ? exponent : 1u) - 1;  // grid position of its last bit
    const int first = lsb >> 5, shift = lsb & 31;
    // significand * 2^shift < 2^84: 32-bit parts at bins first, first + 1, first + 2
    const int64_t p0 = int64_t((significand << shift) & 0xffffffffu);
    const int64_t p1 = int64_t((significand >> (32 - shift)) & 0xffffffffu);
    const int64_t p2 = shift ? int64_t(significand >> (64 - shift)) : 0;
    const int32_t top = first + (p2 ? 2 : (p1 ? 1 : 0));
    if (top > c.top) Raise(c, top);
    const int64_t negate = -int64_t(bits >> 63);  // 0 or -1: (p ^ negate) - negate is +-p
    const unsigned k = unsigned(c.top - first);   // slot of part 0; parts 1, 2 sit one, two higher
    if (k < kBins) c.bin[k] += (p0 ^ negate) - negate;
    if (k - 1 < unsigned(kBins)) c.bin[k - 1] += (p1 ^ negate) - negate;
    if (k - 2 < unsigned(kBins)) c.bin[k - 2] += (p2 ^ negate) - negate;
  }
  // Moves the window up so that it ends at bin `top` (> c.top).
  static void Raise(Cell& c, int32_t top);
  static double CellValue(const Cell& c);

  std::vector<Cell> cells_;
};

}  // namespace haze
