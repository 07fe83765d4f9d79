#include "integrators/upbp/point_grid.h"

#include <tbb/parallel_for.h>

#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace haze {

namespace {
// Below this many points the bucket keys are computed on the calling thread.
constexpr size_t kParallelKeyThreshold = size_t{1} << 15;
}  // namespace

void PointGrid::Build(const Vec3* points, size_t count, double radius) {
  if (!(radius >= 0) || !std::isfinite(radius)) {
    throw std::invalid_argument("PointGrid: the radius must be finite and >= 0");
  }
  if (count > std::numeric_limits<uint32_t>::max() - 1) {
    throw std::invalid_argument("PointGrid: more than 2^32 - 2 points");
  }
  radius_ = radius;
  radius_sq_ = radius * radius;
  search_half_width_ = radius * (1 + 1e-9);
  sorted_index_.clear();
  sorted_points_.clear();
  bucket_begin_.clear();
  if (count == 0) return;

  Bounds3 bounds;
  for (size_t i = 0; i < count; ++i) bounds.Extend(points[i]);
  origin_ = bounds.lo;
  upper_ = bounds.hi;
  double max_abs = 0;
  for (int k = 0; k < 3; ++k) max_abs = std::max({max_abs, std::abs(bounds.lo[k]), std::abs(bounds.hi[k])});
  // 2r, but never so small against the coordinates that rounding could
  // stretch a query over more than kMaxCellsPerAxis cells, nor 0 or inf.
  cell_size_ = std::max({2 * radius, std::ldexp(max_abs, -40), std::numeric_limits<double>::min()});
  if (!std::isfinite(cell_size_)) cell_size_ = std::numeric_limits<double>::max();
  inv_cell_size_ = 1 / cell_size_;
  for (int k = 0; k < 3; ++k) {
    max_cell_[k] = int64_t{1} << 62;  // no clamp yet: cells span at most 2^41 per axis
    max_cell_[k] = CellCoord(bounds.hi[k], k);
  }

  const size_t buckets = std::bit_ceil(count);
  bucket_mask_ = buckets - 1;
  point_bucket_.resize(count);
  auto key_range = [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      const Vec3& p = points[i];
      point_bucket_[i] = Bucket(CellCoord(p.x, 0), CellCoord(p.y, 1), CellCoord(p.z, 2));
    }
  };
  if (count < kParallelKeyThreshold) {
    key_range(0, count);
  } else {
    // Each key depends on its own point only: the same for any thread count.
    tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 4096),
                      [&](const tbb::blocked_range<size_t>& r) { key_range(r.begin(), r.end()); });
  }

  // Counting sort, stable: increasing indices inside each bucket.
  bucket_begin_.assign(buckets + 1, 0);
  for (size_t i = 0; i < count; ++i) ++bucket_begin_[point_bucket_[i] + 1];
  for (size_t b = 0; b < buckets; ++b) bucket_begin_[b + 1] += bucket_begin_[b];
  sorted_index_.resize(count);
  sorted_points_.resize(count);
  // Each bucket's begin serves as its write cursor, shifted back afterwards.
  for (size_t i = 0; i < count; ++i) {
    const uint32_t slot = bucket_begin_[point_bucket_[i]]++;
    sorted_index_[slot] = static_cast<uint32_t>(i);
    sorted_points_[slot] = points[i];
  }
  // Every cursor now sits at its bucket's end, the next bucket's begin.
  for (size_t b = buckets; b > 0; --b) bucket_begin_[b] = bucket_begin_[b - 1];
  bucket_begin_[0] = 0;
}

size_t PointGrid::MemoryBytes() const {
  return sizeof(*this) + bucket_begin_.capacity() * sizeof(uint32_t) +
         sorted_index_.capacity() * sizeof(uint32_t) + sorted_points_.capacity() * sizeof(Vec3) +
         point_bucket_.capacity() * sizeof(uint32_t);
}

}  // namespace haze
