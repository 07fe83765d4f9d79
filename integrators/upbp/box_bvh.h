// BoxBvh: a bounding volume hierarchy over one pass's axis-aligned boxes, for
// the UPBP estimators that query with camera rays (Krivanek et al. 2014):
// photon points as spheres of radius r ("point x beam") and photon beams as
// capsules of radius r (split by the caller into short pieces), 10^5..10^6
// small boxes against ray segments as long as the scene.
//
// Design: rebuilt every pass, so the build must be cheap. The boxes are
// sorted once by the Morton code of their centres (radix sort); every node
// is then a contiguous run of that order, and its split is the SAH's best
// among 16 bins, the Morton cells 4 levels below the node's first differing
// code bit: binned SAH whose bins are found by binary search and whose
// partition moves no data (a split is a position), leaves of at most 4
// boxes. One flat depth-first node array (first child next to its parent,
// the second child's index stored); the boxes themselves are stored in leaf
// order, so a leaf's boxes are tested from one contiguous run. Boxes are
// floats rounded outward (they contain the double boxes), nodes the exact
// float unions of their boxes. The segment test is a double slab test made
// conservative (Ize 2013: far distances widened by 1 + 2 gamma(4)) and monotone
// in the box, so a node test never rejects a box that the same test accepts:
// a query returns exactly the boxes that Overlaps() accepts. Traversal order
// is the tree's (first child first), not by distance: every overlapping box
// is wanted, so ordering would only cost. Deterministic: the sort is stable
// and above 100k boxes the top subtrees are built in parallel
// (tbb::parallel_invoke) into their own arrays, then flattened in the fixed
// depth-first order; the arrays are the same for any thread count.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>
#include <vector>

#include "engine/core/math.h"

namespace haze {

class BoxBvh {
 public:
  /// Plain data (left uninitialised: the builder makes many on the stack).
  struct FloatBox {
    std::array<float, 3> lo;
    std::array<float, 3> hi;
  };
  /// count == 0: interior node, children at (this index + 1) and offset.
  /// count > 0: leaf over prims()[offset, offset + count).
  struct Node {
    FloatBox box;
    uint32_t offset = 0;
    uint32_t count = 0;
  };
  /// A stored box and the index it had in Build's input.
  struct Prim {
    FloatBox box;
    uint32_t index = 0;
  };
  /// A query segment with its reciprocal direction, prepared once per query.
  struct Segment {
    Vec3 origin;
    Vec3 inv_dir;
    Vec3 inv_dir_far;            // inv_dir x (1 + 2 gamma(4)): far distances rounded up
    double t_max_robust = 0;     // t_max widened the same way, finite
    unsigned negative_mask = 0;  // bit k: sign bit of inv_dir[k] (so -0 counts as negative)
  };

  static constexpr uint32_t kMaxLeafSize = 4;
  // The SAH splits stop this deep and halve index ranges instead, so a
  // traversal stack of kStackSize entries always suffices (depth <= 64 + 31).
  static constexpr int kMaxSahDepth = 64;
  static constexpr int kStackSize = 128;

  /// Indexes boxes[0, count) (lo <= hi; empty or NaN boxes are never
  /// reported). Reuses the previous pass's storage.
  void Build(const Bounds3* boxes, size_t count);

  /// Calls visit(uint32_t prim) once for each box overlapping the segment
  /// origin + t dir, t in [0, t_max] (Overlaps()): dir need not be unit and
  /// may have zero components (the segment then stays in the box's closed
  /// slab or misses it), t_max may be +inf, dir = 0 is the point origin.
  template <class F>
  void QuerySegment(const Vec3& origin, const Vec3& dir, double t_max, F&& visit) const;
  /// Calls visit(uint32_t prim) once for each box containing x (Contains()).
  template <class F>
  void QueryPoint(const Vec3& x, F&& visit) const;

  /// The float box stored for a double box: the smallest float box around it.
  static FloatBox RoundOutward(const Bounds3& box);
  static Segment MakeSegment(const Vec3& origin, const Vec3& dir, double t_max);
  /// The closed box meets the segment, conservatively: touching contact
  /// within double rounding counts as a hit.
  static bool Overlaps(const FloatBox& box, const Segment& segment);
  static bool Contains(const FloatBox& box, const Vec3& x);

  size_t size() const { return prims_.size(); }
  std::span<const Node> nodes() const { return nodes_; }
  std::span<const Prim> prims() const { return prims_; }
  /// Bytes held (vector capacities), including the build's scratch.
  size_t MemoryBytes() const;

 private:
  template <class NodeTest, class PrimTest, class F>
  void Traverse(const NodeTest& node_test, const PrimTest& prim_test, F& visit) const;
  template <int kAxis, bool kNegative>
  static void ClipSlab(const FloatBox& box, const Segment& s, double& t_near, double& t_far);
  template <unsigned kNegativeMask>
  static bool OverlapsSigned(const FloatBox& box, const Segment& s);
  /// f(std::integral_constant<unsigned, negative_mask>()).
  template <class F>
  static decltype(auto) WithSigns(unsigned negative_mask, F&& f);

  std::vector<Node> nodes_;
  std::vector<Prim> prims_;
  // Build scratch, kept for the next pass: Morton codes in sorted order and
  // the input index of each, and the radix sort's second buffers.
  std::vector<uint64_t> codes_, codes_scratch_;
  std::vector<uint32_t> order_, order_scratch_;
};

template <int kAxis, bool kNegative>
inline void BoxBvh::ClipSlab(const FloatBox& box, const Segment& s, double& t_near, double& t_far) {
  const double near_plane = kNegative ? box.hi[kAxis] : box.lo[kAxis];
  const double far_plane = kNegative ? box.lo[kAxis] : box.hi[kAxis];
  const double tn = (near_plane - s.origin[kAxis]) * s.inv_dir[kAxis];
  const double tf = (far_plane - s.origin[kAxis]) * s.inv_dir_far[kAxis];
  // A zero direction component gives +-inf (outside the slab: a miss) or
  // NaN (the origin on the slab's plane: no constraint); NaN compares false.
  t_near = tn > t_near ? tn : t_near;
  t_far = tf < t_far ? tf : t_far;
}

template <unsigned kNegativeMask>
inline bool BoxBvh::OverlapsSigned(const FloatBox& box, const Segment& s) {
  double t_near = 0, t_far = s.t_max_robust;
  ClipSlab<0, (kNegativeMask & 1) != 0>(box, s, t_near, t_far);
  ClipSlab<1, (kNegativeMask & 2) != 0>(box, s, t_near, t_far);
  ClipSlab<2, (kNegativeMask & 4) != 0>(box, s, t_near, t_far);
  return t_near <= t_far;
}

template <class F>
inline decltype(auto) BoxBvh::WithSigns(unsigned negative_mask, F&& f) {
  switch (negative_mask) {
    case 0:
      return f(std::integral_constant<unsigned, 0>());
    case 1:
      return f(std::integral_constant<unsigned, 1>());
    case 2:
      return f(std::integral_constant<unsigned, 2>());
    case 3:
      return f(std::integral_constant<unsigned, 3>());
    case 4:
      return f(std::integral_constant<unsigned, 4>());
    case 5:
      return f(std::integral_constant<unsigned, 5>());
    case 6:
      return f(std::integral_constant<unsigned, 6>());
    default:
      return f(std::integral_constant<unsigned, 7>());
  }
}

inline bool BoxBvh::Overlaps(const FloatBox& box, const Segment& s) {
  return WithSigns(s.negative_mask, [&](auto mask) { return OverlapsSigned<decltype(mask)::value>(box, s); });
}

inline bool BoxBvh::Contains(const FloatBox& box, const Vec3& x) {
  return x.x >= box.lo[0] && x.x <= box.hi[0] && x.y >= box.lo[1] && x.y <= box.hi[1] && x.z >= box.lo[2] &&
         x.z <= box.hi[2];
}

template <class NodeTest, class PrimTest, class F>
void BoxBvh::Traverse(const NodeTest& node_test, const PrimTest& prim_test, F& visit) const {
  if (nodes_.empty()) return;
  uint32_t stack[kStackSize];
  int stack_size = 0;
  uint32_t current = 0;
  for (;;) {
    const Node& node = nodes_[current];
    if (node_test(node.box)) {
      if (node.count == 0) {
        stack[stack_size++] = node.offset;
        ++current;
        continue;
      }
      const uint32_t end = node.offset + node.count;
      for (uint32_t i = node.offset; i < end; ++i) {
        if (prim_test(prims_[i].box)) visit(prims_[i].index);
      }
    }
    if (stack_size == 0) return;
    current = stack[--stack_size];
  }
}

template <class F>
void BoxBvh::QuerySegment(const Vec3& origin, const Vec3& dir, double t_max, F&& visit) const {
  const Segment segment = MakeSegment(origin, dir, t_max);
  // The direction's signs as template arguments: no plane selection per test.
  WithSigns(segment.negative_mask, [&](auto mask) {
    const auto test = [&segment](const FloatBox& box) {
      return OverlapsSigned<decltype(mask)::value>(box, segment);
    };
    Traverse(test, test, visit);
  });
}

template <class F>
void BoxBvh::QueryPoint(const Vec3& x, F&& visit) const {
  const auto test = [&x](const FloatBox& box) { return Contains(box, x); };
  Traverse(test, test, visit);
}

}  // namespace haze
