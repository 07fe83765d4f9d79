// PointGrid: fixed-radius neighbour search over one pass's photon points (the
// "point x point" estimators of UPBP, Krivanek et al. 2014): rebuilt every
// pass, queried from camera-side points with the pass's one radius r.
//
// Design: a hashed uniform grid of cell size 2r. A query ball of radius r
// then overlaps 2 cells per axis (8 in all; 3 only within a 1e-9 r margin)
// instead of 3 (27) with cells of size r: fewer hash look-ups, each a likely
// cache miss, against more points scanned per query, which are cheap because
// a copy of the positions is stored in cell order (one contiguous run per
// bucket). Measured on 2^16 and 2^20 uniform points, r = 0.01: queries take
// a third to a half of the time they take with cells of r. The table has a
// power of two >= count buckets; a counting sort puts each bucket's points
// into a contiguous range in increasing index order, so contents and visit
// order depend on the input alone (never on threads). Distinct cells may
// share a bucket: the distance test rejects the strangers and each query
// scans every bucket at most once, so no point is missed or visited twice.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "engine/core/math.h"

namespace haze {

class PointGrid {
 public:
  /// Indexes points[0, count) for queries of radius `radius` (>= 0, finite;
  /// std::invalid_argument otherwise). The positions are copied: `points`
  /// may change or go away after Build. Points must be finite. Reuses the
  /// previous pass's storage.
  void Build(const Vec3* points, size_t count, double radius);

  /// Calls visit(uint32_t index) once for every point p with
  /// LengthSquared(p - x) <= r * r (evaluated exactly so, in double), bucket
  /// by bucket in a fixed order, increasing indices inside a bucket.
  template <class F>
  void Query(const Vec3& x, F&& visit) const;

  size_t size() const { return sorted_index_.size(); }
  double radius() const { return radius_; }
  double cell_size() const { return cell_size_; }
  size_t bucket_count() const { return bucket_begin_.empty() ? 0 : bucket_begin_.size() - 1; }
  /// Bytes held (vector capacities), including the build's scratch.
  size_t MemoryBytes() const;

 private:
  // Spans of more than 3 cells on an axis need a precision loss that Build's
  // choice of cell size excludes; Query then scans everything (still exact).
  static constexpr int kMaxCellsPerAxis = 3;

  int64_t CellCoord(double v, int axis) const;
  uint32_t Bucket(int64_t cx, int64_t cy, int64_t cz) const;
  template <class F>
  void ScanBucket(uint32_t bucket, const Vec3& x, F& visit) const;

  double radius_ = 0;
  double radius_sq_ = 0;
  // The query box is inflated by this (relative 1e-9 of r): a point that
  // passes the rounded distance test lies inside it in exact arithmetic, so
  // its cell is within the monotone cell range of the rounded box corners.
  double search_half_width_ = 0;
  double cell_size_ = 0;
  double inv_cell_size_ = 0;
  Vec3 origin_;                         // lowest corner of the points' bounds
  Vec3 upper_;                          // highest corner
  int64_t max_cell_[3] = {};            // cells are in [0, max_cell_] on each axis
  uint64_t bucket_mask_ = 0;            // bucket_count() - 1
  std::vector<uint32_t> bucket_begin_;  // bucket b holds sorted entries [begin[b], begin[b + 1])
  std::vector<uint32_t> sorted_index_;  // original point indices, bucket by bucket
  std::vector<Vec3> sorted_points_;     // positions in the same order
  std::vector<uint32_t> point_bucket_;  // build scratch: bucket of each input point
};

inline int64_t PointGrid::CellCoord(double v, int axis) const {
  // Monotone in v (rounded subtraction and scaling are), clamped to the grid.
  double s = std::floor((v - origin_[axis]) * inv_cell_size_);
  if (!(s >= 0)) s = 0;  // also NaN
  const double hi = static_cast<double>(max_cell_[axis]);
  if (s > hi) s = hi;
  return static_cast<int64_t>(s);
}

inline uint32_t PointGrid::Bucket(int64_t cx, int64_t cy, int64_t cz) const {
  uint64_t h = static_cast<uint64_t>(cx) * 0x9E3779B97F4A7C15ull;
  h ^= static_cast<uint64_t>(cy) * 0xC2B2AE3D27D4EB4Full;
  h ^= static_cast<uint64_t>(cz) * 0x165667B19E3779F9ull;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 32;
  return static_cast<uint32_t>(h & bucket_mask_);
}

template <class F>
inline void PointGrid::ScanBucket(uint32_t bucket, const Vec3& x, F& visit) const {
  const uint32_t end = bucket_begin_[bucket + 1];
  for (uint32_t i = bucket_begin_[bucket]; i < end; ++i) {
    if (LengthSquared(sorted_points_[i] - x) <= radius_sq_) visit(sorted_index_[i]);
  }
}

template <class F>
void PointGrid::Query(const Vec3& x, F&& visit) const {
  if (sorted_index_.empty()) return;
  int64_t lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {
    // Farther than the radius outside the points' bounds: nothing to find
    // (the clamped cell range would otherwise scan the border cells).
    const double below = x[k] - search_half_width_, above = x[k] + search_half_width_;
    if (above < origin_[k] || below > upper_[k]) return;
    lo[k] = CellCoord(below, k);
    hi[k] = CellCoord(above, k);
    if (hi[k] - lo[k] >= kMaxCellsPerAxis) {
      for (uint32_t b = 0; b < bucket_count(); ++b) ScanBucket(b, x, visit);
      return;
    }
  }
  uint32_t seen[kMaxCellsPerAxis * kMaxCellsPerAxis * kMaxCellsPerAxis];
  int seen_count = 0;
  for (int64_t cz = lo[2]; cz <= hi[2]; ++cz) {
    for (int64_t cy = lo[1]; cy <= hi[1]; ++cy) {
      for (int64_t cx = lo[0]; cx <= hi[0]; ++cx) {
        const uint32_t b = Bucket(cx, cy, cz);
        if (bucket_begin_[b] == bucket_begin_[b + 1]) continue;
        bool scanned = false;
        for (int i = 0; i < seen_count; ++i) scanned |= seen[i] == b;
        if (scanned) continue;
        seen[seen_count++] = b;
        ScanBucket(b, x, visit);
      }
    }
  }
}

}  // namespace haze
