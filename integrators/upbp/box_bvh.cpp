#include "integrators/upbp/box_bvh.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <bit>
#include <limits>
#include <memory>
#include <stdexcept>
#include <utility>

namespace haze {

namespace {

using FloatBox = BoxBvh::FloatBox;
using Node = BoxBvh::Node;
using Prim = BoxBvh::Prim;

// Morton codes: 21 bits per axis of the centroid, quantised over the
// centroids' bounds (63 bits). The SAH bins of a node are the Morton cells
// kBinLevels levels below its first differing bit: 2^kBinLevels bins.
constexpr int kBitsPerAxis = 21;
constexpr int kBinLevels = 4;
constexpr int kBins = 1 << kBinLevels;
// Cost of an interior node relative to one box test: both children are
// tested whenever it is entered.
constexpr float kTraversalCost = 2;
// Parallel build only above this many boxes, and then for subtrees of at
// least kParallelSubtreeSize boxes (smaller ones are one task each).
constexpr size_t kParallelBuildThreshold = 100000;
constexpr uint32_t kParallelSubtreeSize = uint32_t{1} << 15;
constexpr size_t kParallelGrain = 8192;
constexpr float kInfF = std::numeric_limits<float>::infinity();

float RoundDown(double v) {
  const float f = static_cast<float>(v);
  return static_cast<double>(f) > v ? std::nextafter(f, -kInfF) : f;
}
float RoundUp(double v) {
  const float f = static_cast<float>(v);
  return static_cast<double>(f) < v ? std::nextafter(f, kInfF) : f;
}

FloatBox EmptyBox() { return {{kInfF, kInfF, kInfF}, {-kInfF, -kInfF, -kInfF}}; }

// NaN-ignoring min/max, so a NaN box cannot poison its node.
void Extend(FloatBox& a, const FloatBox& b) {
  for (int k = 0; k < 3; ++k) {
    a.lo[k] = b.lo[k] < a.lo[k] ? b.lo[k] : a.lo[k];
    a.hi[k] = b.hi[k] > a.hi[k] ? b.hi[k] : a.hi[k];
  }
}

FloatBox BoundsOf(const Prim* prims, uint32_t begin, uint32_t end) {
  // Accumulated in locals: through the result's memory every box would wait
  // for the previous one's store.
  float lo0 = kInfF, lo1 = kInfF, lo2 = kInfF, hi0 = -kInfF, hi1 = -kInfF, hi2 = -kInfF;
  for (uint32_t i = begin; i < end; ++i) {
    const FloatBox& b = prims[i].box;
    lo0 = b.lo[0] < lo0 ? b.lo[0] : lo0;
    lo1 = b.lo[1] < lo1 ? b.lo[1] : lo1;
    lo2 = b.lo[2] < lo2 ? b.lo[2] : lo2;
    hi0 = b.hi[0] > hi0 ? b.hi[0] : hi0;
    hi1 = b.hi[1] > hi1 ? b.hi[1] : hi1;
    hi2 = b.hi[2] > hi2 ? b.hi[2] : hi2;
  }
  return {{lo0, lo1, lo2}, {hi0, hi1, hi2}};
}

// SAH's measure of a box: half its surface area, or its half perimeter where
// the node is flat (points on a line or in a plane), so costs still differ.
float Measure(const FloatBox& b, bool perimeter) {
  const float dx = b.hi[0] - b.lo[0], dy = b.hi[1] - b.lo[1], dz = b.hi[2] - b.lo[2];
  if (!(dx >= 0 && dy >= 0 && dz >= 0)) return 0;  // empty
  return perimeter ? dx + dy + dz : dx * dy + dy * dz + dz * dx;
}

// The 21 low bits of v spread to every third bit.
uint64_t SpreadBits(uint64_t v) {
  v &= (uint64_t{1} << kBitsPerAxis) - 1;
  v = (v | v << 32) & 0x1F00000000FFFFull;
  v = (v | v << 16) & 0x1F0000FF0000FFull;
  v = (v | v << 8) & 0x100F00F00F00F00Full;
  v = (v | v << 4) & 0x10C30C30C30C30C3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}

// Centroid quantisation over the centroids' bounds (double, from the input).
struct CodeFrame {
  Vec3 lo, scale;
  uint64_t Code(const Bounds3& box) const {
    uint64_t code = 0;
    for (int k = 0; k < 3; ++k) {
      const double q = (0.5 * (box.lo[k] + box.hi[k]) - lo[k]) * scale[k];
      constexpr double kMax = static_cast<double>((1 << kBitsPerAxis) - 1);
      const uint64_t cell = q > 0 ? static_cast<uint64_t>(q < kMax ? q : kMax) : 0;  // NaN: 0
      code |= SpreadBits(cell) << (2 - k);
    }
    return code;
  }
};

// Stable LSD radix sort of (code, order) by code, 11 bits a pass; the input
// order is 0..n-1, so equal codes stay in index order.
void RadixSort(std::vector<uint64_t>& codes, std::vector<uint32_t>& order, std::vector<uint64_t>& codes_tmp,
               std::vector<uint32_t>& order_tmp) {
  constexpr int kDigitBits = 11;
  constexpr size_t kBuckets = size_t{1} << kDigitBits;
  const size_t n = codes.size();
  codes_tmp.resize(n);
  order_tmp.resize(n);
  std::vector<uint32_t> start(kBuckets);
  for (int shift = 0; shift < 3 * kBitsPerAxis; shift += kDigitBits) {
    std::fill(start.begin(), start.end(), 0);
    for (size_t i = 0; i < n; ++i) ++start[(codes[i] >> shift) & (kBuckets - 1)];
    if (start[(codes[0] >> shift) & (kBuckets - 1)] == n) continue;  // one digit: nothing moves
    uint32_t sum = 0;
    for (uint32_t& s : start) sum += std::exchange(s, sum);
    for (size_t i = 0; i < n; ++i) {
      const uint32_t slot = start[(codes[i] >> shift) & (kBuckets - 1)]++;
      codes_tmp[slot] = codes[i];
      order_tmp[slot] = order[i];
    }
    codes.swap(codes_tmp);
    order.swap(order_tmp);
  }
}

struct Split {
  bool leaf = false;
  uint32_t mid = 0;
  FloatBox left, right;
};

// A subtree built on one task: either a flat depth-first node array whose
// second-child offsets count from its own start, or one interior node whose
// children were built in parallel.
struct Subtree {
  std::vector<Node> nodes;
  Node root;
  std::unique_ptr<Subtree> children[2];
};

// Top-down over prims sorted by Morton code: every node is a contiguous run,
// so choosing a split moves no data.
class Builder {
 public:
  Builder(const Prim* prims, const uint64_t* codes) : prims_(prims), codes_(codes) {}

  void BuildSequential(uint32_t begin, uint32_t end, const FloatBox& bounds, int depth,
                       std::vector<Node>& out) const {
    const size_t index = out.size();
    out.push_back({bounds, 0, 0});
    const Split split = Choose(begin, end, bounds, depth);
    if (split.leaf) {
      out[index].offset = begin;
      out[index].count = end - begin;
      return;
    }
    BuildSequential(begin, split.mid, split.left, depth + 1, out);
    out[index].offset = static_cast<uint32_t>(out.size());
    BuildSequential(split.mid, end, split.right, depth + 1, out);
  }

  std::unique_ptr<Subtree> BuildParallel(uint32_t begin, uint32_t end, const FloatBox& bounds,
                                         int depth) const {
    auto tree = std::make_unique<Subtree>();
    if (end - begin < kParallelSubtreeSize) {
      tree->nodes.reserve(2 * size_t{end - begin} - 1);  // the most a subtree can have: never regrown
      BuildSequential(begin, end, bounds, depth, tree->nodes);
      return tree;
    }
    const Split split = Choose(begin, end, bounds, depth);  // never a leaf: too many boxes
    tree->root = {bounds, 0, 0};
    tbb::parallel_invoke([&] { tree->children[0] = BuildParallel(begin, split.mid, split.left, depth + 1); },
                         [&] { tree->children[1] = BuildParallel(split.mid, end, split.right, depth + 1); });
    return tree;
  }

  static void Flatten(const Subtree& tree, std::vector<Node>& out) {
    if (!tree.children[0]) {
      const uint32_t base = static_cast<uint32_t>(out.size());
      for (Node node : tree.nodes) {
        if (node.count == 0) node.offset += base;
        out.push_back(node);
      }
      return;
    }
    const size_t index = out.size();
    out.push_back(tree.root);
    Flatten(*tree.children[0], out);
    out[index].offset = static_cast<uint32_t>(out.size());
    Flatten(*tree.children[1], out);
  }

 private:
  // Leaf, or the SAH's best split among the Morton-cell bins of [begin, end)
  // (equal codes or too deep: the range halved).
  Split Choose(uint32_t begin, uint32_t end, const FloatBox& bounds, int depth) const {
    const uint32_t count = end - begin;
    Split split;
    if (count == 1) {
      split.leaf = true;
      return split;
    }
    const uint64_t differing = codes_[begin] ^ codes_[end - 1];
    if (differing == 0 || depth >= BoxBvh::kMaxSahDepth) {
      if (count <= BoxBvh::kMaxLeafSize) {
        split.leaf = true;
        return split;
      }
      split.mid = begin + count / 2;
      split.left = BoundsOf(prims_, begin, split.mid);
      split.right = BoundsOf(prims_, split.mid, end);
      return split;
    }
    // Sorted codes share every bit above the highest differing one, so the
    // next kBinLevels bits (the bin) never decrease along the range: each
    // non-empty bin is a run, found by binary search.
    const int top_bit = 63 - std::countl_zero(differing);
    const int shift = std::max(top_bit + 1 - kBinLevels, 0);
    const uint64_t mask = (uint64_t{1} << (top_bit + 1 - shift)) - 1;
    struct Bin {
      uint32_t begin;
      FloatBox box;
    };
    Bin bins[kBins];
    int bin_count = 0;
    for (uint32_t pos = begin; pos < end;) {
      const uint64_t bin = (codes_[pos] >> shift) & mask;
      const uint64_t* run_end = std::partition_point(
          codes_ + pos, codes_ + end, [&](uint64_t c) { return ((c >> shift) & mask) <= bin; });
      const uint32_t next = static_cast<uint32_t>(run_end - codes_);
      bins[bin_count++] = {pos, BoundsOf(prims_, pos, next)};
      pos = next;
    }

    // At least two bins (the top differing bit): bin_count - 1 candidates.
    const bool perimeter = !(Measure(bounds, false) > 0);
    float right_cost[kBins];  // measure x count of bins [j, bin_count)
    FloatBox right_boxes[kBins];
    FloatBox box = EmptyBox();
    for (int j = bin_count - 1; j > 0; --j) {
      Extend(box, bins[j].box);
      right_boxes[j] = box;
      right_cost[j] = Measure(box, perimeter) * static_cast<float>(end - bins[j].begin);
    }
    int best = 1;
    float best_cost = kInfF;
    box = EmptyBox();
    for (int j = 1; j < bin_count; ++j) {
      Extend(box, bins[j - 1].box);
      const float cost = Measure(box, perimeter) * static_cast<float>(bins[j].begin - begin) + right_cost[j];
      if (cost < best_cost) {
        best_cost = cost;
        best = j;
        split.left = box;
      }
    }
    if (count <= BoxBvh::kMaxLeafSize) {
      const float parent = Measure(bounds, perimeter);
      if (parent * static_cast<float>(count) <= parent * kTraversalCost + best_cost) {
        split.leaf = true;
        return split;
      }
    }
    split.mid = bins[best].begin;
    split.right = right_boxes[best];
    return split;
  }

  const Prim* prims_;
  const uint64_t* codes_;
};

template <class F>
void ForRange(bool parallel, size_t count, const F& body) {
  if (!parallel) {
    body(size_t{0}, count);
    return;
  }
  tbb::parallel_for(tbb::blocked_range<size_t>(0, count, kParallelGrain),
                    [&](const tbb::blocked_range<size_t>& r) { body(r.begin(), r.end()); });
}

}  // namespace

BoxBvh::FloatBox BoxBvh::RoundOutward(const Bounds3& box) {
  FloatBox out;
  for (int k = 0; k < 3; ++k) {
    out.lo[k] = RoundDown(box.lo[k]);
    out.hi[k] = RoundUp(box.hi[k]);
  }
  return out;
}

BoxBvh::Segment BoxBvh::MakeSegment(const Vec3& origin, const Vec3& dir, double t_max) {
  // Four roundings reach a far distance: the reciprocal, its widening, the
  // subtraction and the product; a near one takes three. With the unit
  // roundoff u, 1 + 2 gamma(4) = 1 + 8u / (1 - 4u) covers both (Ize 2013's
  // argument), so a box the exact segment touches always passes.
  constexpr double kUnitRoundoff = 0x1.0p-53;
  constexpr double kRobust = 1 + 2 * (4 * kUnitRoundoff / (1 - 4 * kUnitRoundoff));
  Segment s;
  s.origin = origin;
  for (int k = 0; k < 3; ++k) {
    s.inv_dir[k] = 1 / dir[k];
    s.inv_dir_far[k] = s.inv_dir[k] * kRobust;
    if (std::signbit(s.inv_dir[k])) s.negative_mask |= 1u << k;
  }
  // Capped at the largest double: a zero direction component outside the
  // slab gives t_near = +inf, which must then fail t_near <= t_far.
  s.t_max_robust = std::min(t_max * kRobust, std::numeric_limits<double>::max());
  return s;
}

void BoxBvh::Build(const Bounds3* boxes, size_t count) {
  if (count > std::numeric_limits<uint32_t>::max() / 2) {
    throw std::invalid_argument("BoxBvh: more than 2^31 - 1 boxes");
  }
  nodes_.clear();
  prims_.resize(count);
  codes_.resize(count);
  order_.resize(count);
  if (count == 0) return;
  const bool parallel = count > kParallelBuildThreshold;

  Bounds3 centroids;
  for (size_t i = 0; i < count; ++i) centroids.Extend((boxes[i].lo + boxes[i].hi) * 0.5);
  CodeFrame frame{centroids.lo, Vec3()};
  for (int k = 0; k < 3; ++k) {
    const double extent = centroids.hi[k] - centroids.lo[k];
    frame.scale[k] = extent > 0 && std::isfinite(extent) ? std::ldexp(1.0, kBitsPerAxis) / extent : 0;
  }
  ForRange(parallel, count, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      codes_[i] = frame.Code(boxes[i]);
      order_[i] = static_cast<uint32_t>(i);
    }
  });
  RadixSort(codes_, order_, codes_scratch_, order_scratch_);
  ForRange(parallel, count, [&](size_t begin, size_t end) {
    // A random gather: prefetched, as it would otherwise wait on every miss.
    constexpr size_t kPrefetchDistance = 16;
    for (size_t i = begin; i < end; ++i) {
      if (i + kPrefetchDistance < end) __builtin_prefetch(&boxes[order_[i + kPrefetchDistance]]);
      prims_[i] = {RoundOutward(boxes[order_[i]]), order_[i]};
    }
  });

  const FloatBox bounds = BoundsOf(prims_.data(), 0, static_cast<uint32_t>(count));
  const Builder builder(prims_.data(), codes_.data());
  if (parallel) {
    Builder::Flatten(*builder.BuildParallel(0, static_cast<uint32_t>(count), bounds, 0), nodes_);
  } else {
    builder.BuildSequential(0, static_cast<uint32_t>(count), bounds, 0, nodes_);
  }
}

size_t BoxBvh::MemoryBytes() const {
  return sizeof(*this) + nodes_.capacity() * sizeof(Node) + prims_.capacity() * sizeof(Prim) +
         (codes_.capacity() + codes_scratch_.capacity()) * sizeof(uint64_t) +
         (order_.capacity() + order_scratch_.capacity()) * sizeof(uint32_t);
}

}  // namespace haze
