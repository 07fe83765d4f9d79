// Order-independent sums of floats and of their squares, for films that must
// merge bitwise (ARCHITECTURE.md, "Determinism"; docs/sharding.md).
//
// A double running sum depends on the order and grouping of its terms, so a
// film summed as passes 0..n-1 and one merged from shards [0, k) + [k, n)
// differ in the last bits, and the variance layer (a difference of two large
// sums) in more. Here every term is cut, on a grid of binary exponents fixed
// once for all, into 32-bit integer parts, and parts add as 64-bit integers:
// integer addition is associative, so the sum is a function of the set of
// terms alone, whatever the order, the threads or the shard split.
//
// Each accumulator keeps the kBins grid bins ending at the highest bin any
// term has reached (its "top"); parts below that window are dropped. Which
// parts survive depends only on the final top, so dropping is order-free as
// well. With 3 bins of 32 bits the window spans 96 bits: every term larger
// than 2^-64 of the largest term is summed exactly (a double keeps 2^-53).
// A bin gains less than 2^32 per term, so 2^31 terms cannot overflow it.
//
// Terms are floats (a pass's pixel estimate); their squares are formed
// exactly (48-bit products). Non-finite terms are the caller's to refuse.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace haze {

class ExactSums {
 public:
  static constexpr int kBins = 3;
  /// What one accumulator adds: the terms themselves, or their squares.
  enum class Of : uint8_t { kValues, kSquares };

  ExactSums() = default;
  ExactSums(size_t size, Of of);

  size_t size() const { return top_.size(); }
  Of of() const { return of_; }

  /// Adds term x (finite) to accumulator i (x^2 for kSquares).
  void Add(size_t i, float x) {
    if (x != 0.0f) Deposit(i, x);
  }
  /// Adds every accumulator of `other` (same size and kind).
  void Merge(const ExactSums& other);
  /// The sum of accumulator i, rounded once to double.
  double Value(size_t i) const;
  void Clear();

  /// Raw state, for film files: per accumulator its top bin (kEmpty when no
  /// term was added) and kBins bins, highest first.
  static constexpr int32_t kEmpty = INT32_MIN;
  const std::vector<int32_t>& tops() const { return top_; }
  const std::vector<int64_t>& bins() const { return bins_; }
  /// Restores a state taken from tops()/bins(); throws std::invalid_argument
  /// when the arrays do not fit each other or a top is off the grid.
  void Restore(std::vector<int32_t> tops, std::vector<int64_t> bins);

  bool operator==(const ExactSums& o) const { return of_ == o.of_ && top_ == o.top_ && bins_ == o.bins_; }

 private:
  void Deposit(size_t i, float x);
  // Moves accumulator i's window up so that it ends at bin `top`.
  void Raise(size_t i, int32_t top);

  Of of_ = Of::kValues;
  std::vector<int32_t> top_;
  std::vector<int64_t> bins_;  // [i][k]: bin top_[i] - k
};

}  // namespace haze
