// PointGrid and BoxBvh (integrators/upbp) against brute force: every query
// returns exactly the brute-force set, each index once; builds are the same
// for 1 and 2 threads; degenerate inputs.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cstring>
#include <vector>

#include "engine/core/rng.h"
#include "integrators/upbp/box_bvh.h"
#include "integrators/upbp/point_grid.h"

namespace haze {
namespace {

Vec3 UniformIn(Rng& rng, const Vec3& lo, const Vec3& hi) {
  return {lo.x + rng.Uniform() * (hi.x - lo.x), lo.y + rng.Uniform() * (hi.y - lo.y),
          lo.z + rng.Uniform() * (hi.z - lo.z)};
}

Vec3 UniformDirection(Rng& rng) {
  const double z = 2 * rng.Uniform() - 1, phi = 2 * kPi * rng.Uniform();
  const double s = SafeSqrt(1 - z * z);
  return {s * std::cos(phi), s * std::sin(phi), z};
}

std::vector<Vec3> UniformPoints(uint64_t seed, size_t n) {
  Rng rng(seed, 0, 0);
  std::vector<Vec3> points(n);
  for (Vec3& p : points) p = UniformIn(rng, {-1, -1, -1}, {1, 1, 1});
  return points;
}

// A few tight clusters (spread ~1e-3 .. 1e-1), with a tenth of the points
// exact duplicates of earlier ones.
std::vector<Vec3> ClusteredPoints(uint64_t seed, size_t n) {
  Rng rng(seed, 0, 0);
  std::vector<Vec3> centers(6);
  for (Vec3& c : centers) c = UniformIn(rng, {-1, -1, -1}, {1, 1, 1});
  std::vector<Vec3> points;
  points.reserve(n);
  while (points.size() < n) {
    if (!points.empty() && rng.UniformInt(10) == 0) {
      points.push_back(points[rng.UniformInt(static_cast<uint32_t>(points.size()))]);
      continue;
    }
    const Vec3& c = centers[rng.UniformInt(static_cast<uint32_t>(centers.size()))];
    const double spread = std::pow(10.0, -1 - 2 * rng.Uniform());
    points.push_back(c + UniformDirection(rng) * (spread * rng.Uniform()));
  }
  return points;
}

// Points on the lattice of multiples of r (cell boundaries for cells of r or
// 2r, whatever the grid's origin on the lattice), r a power of two.
std::vector<Vec3> LatticePoints(int per_axis, double r) {
  std::vector<Vec3> points;
  for (int i = 0; i < per_axis; ++i) {
    for (int j = 0; j < per_axis; ++j) {
      for (int k = 0; k < per_axis; ++k) points.push_back(Vec3(i, j, k) * r);
    }
  }
  return points;
}

std::vector<uint32_t> Sorted(std::vector<uint32_t> v) {
  std::sort(v.begin(), v.end());
  return v;
}

std::vector<uint32_t> GridQuery(const PointGrid& grid, const Vec3& x) {
  std::vector<uint32_t> out;
  grid.Query(x, [&](uint32_t i) { out.push_back(i); });
  return out;
}

std::vector<uint32_t> BrutePoints(const std::vector<Vec3>& points, const Vec3& x, double r) {
  std::vector<uint32_t> out;
  for (size_t i = 0; i < points.size(); ++i) {
    if (LengthSquared(points[i] - x) <= r * r) out.push_back(static_cast<uint32_t>(i));
  }
  return out;
}

// Queries at random points, at the stored points, half a radius and exactly
// a radius away from them along an axis.
std::vector<Vec3> GridQueryPoints(const std::vector<Vec3>& points, double r, uint64_t seed, int count) {
  Rng rng(seed, 1, 0);
  std::vector<Vec3> queries;
  for (int i = 0; i < count; ++i) {
    const Vec3& p = points.empty() ? Vec3() : points[rng.UniformInt(static_cast<uint32_t>(points.size()))];
    switch (i % 4) {
      case 0:
        queries.push_back(UniformIn(rng, {-1.2, -1.2, -1.2}, {1.2, 1.2, 1.2}));
        break;
      case 1:
        queries.push_back(p);
        break;
      case 2:
        queries.push_back(p + UniformDirection(rng) * (0.5 * r));
        break;
      default:
        queries.push_back(p + Vec3(i % 3 == 0 ? r : 0, i % 3 == 1 ? r : 0, i % 3 == 2 ? -r : 0));
    }
  }
  return queries;
}

// Returns the number of (query, point) pairs found, so callers can check
// the test was not vacuous.
size_t ExpectGridMatchesBruteForce(const std::vector<Vec3>& points, double r,
                                   const std::vector<Vec3>& queries) {
  PointGrid grid;
  grid.Build(points.data(), points.size(), r);
  EXPECT_EQ(grid.size(), points.size());
  size_t found = 0;
  for (const Vec3& x : queries) {
    const std::vector<uint32_t> got = GridQuery(grid, x);
    const std::vector<uint32_t> sorted = Sorted(got);
    EXPECT_TRUE(std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end()) << "duplicate visit";
    EXPECT_EQ(sorted, BrutePoints(points, x, r)) << "query " << x.x << " " << x.y << " " << x.z << " r " << r;
    found += got.size();
  }
  return found;
}

TEST(PointGridTest, UniformPointsMatchBruteForce) {
  const std::vector<Vec3> points = UniformPoints(1, 20000);
  for (const double r : {0.01, 0.05, 0.2}) {
    EXPECT_GT(ExpectGridMatchesBruteForce(points, r, GridQueryPoints(points, r, 2, 800)), 400u);
  }
}

TEST(PointGridTest, ClusteredPointsWithDuplicatesMatchBruteForce) {
  const std::vector<Vec3> points = ClusteredPoints(3, 20000);
  for (const double r : {1e-4, 3e-3, 0.03, 0.5, 10.0}) {
    const int queries = r < 0.1 ? 600 : 60;  // the big radii find thousands each
    EXPECT_GT(ExpectGridMatchesBruteForce(points, r, GridQueryPoints(points, r, 4, queries)), 60u);
  }
}

TEST(PointGridTest, PointsOnCellBoundariesAndAtExactlyTheRadius) {
  // r = 0.25: lattice points lie on cell faces, and neighbours along an
  // axis are at distance exactly r (included, <=) or 2r (excluded).
  const double r = 0.25;
  std::vector<Vec3> points = LatticePoints(9, r);
  std::vector<Vec3> queries = points;
  for (const Vec3& p : LatticePoints(9, r)) queries.push_back(p + Vec3(r / 2, r / 2, r / 2));
  EXPECT_GT(ExpectGridMatchesBruteForce(points, r, queries), 7 * points.size());
  // Query at a lattice point: itself and its 6 axis neighbours.
  PointGrid grid;
  grid.Build(points.data(), points.size(), r);
  EXPECT_EQ(GridQuery(grid, Vec3(1, 1, 1)).size(), 7u);
  EXPECT_EQ(ExpectGridMatchesBruteForce(points, 2 * r, {Vec3(1, 1, 1)}), 33u);
}

// So few points that the table has 1..8 buckets: the cells around a query
// collide in one bucket, which must still be scanned once only.
TEST(PointGridTest, CollidingBucketsAreScannedOnce) {
  for (size_t n = 1; n <= 9; ++n) {
    std::vector<Vec3> points = UniformPoints(10 + n, n);
    points.push_back(points[0]);  // and a duplicate
    for (const double r : {0.05, 0.4, 1.0, 3.0}) {
      PointGrid grid;
      grid.Build(points.data(), points.size(), r);
      EXPECT_LE(grid.bucket_count(), 16u);
      ExpectGridMatchesBruteForce(points, r, GridQueryPoints(points, r, 20 + n, 200));
    }
  }
}

TEST(PointGridTest, EmptyAndDegenerateInputs) {
  PointGrid grid;
  grid.Build(nullptr, 0, 0.1);
  EXPECT_EQ(grid.size(), 0u);
  EXPECT_TRUE(GridQuery(grid, Vec3()).empty());

  // Radius 0: only exact duplicates of the query.
  const std::vector<Vec3> same(5, Vec3(0.3, -0.1, 0.7));
  grid.Build(same.data(), same.size(), 0);
  EXPECT_EQ(GridQuery(grid, Vec3(0.3, -0.1, 0.7)), (std::vector<uint32_t>{0, 1, 2, 3, 4}));
  EXPECT_TRUE(GridQuery(grid, Vec3(0.3, -0.1, std::nextafter(0.7, 1.0))).empty());

  // Far away, non-finite queries and huge coordinates.
  const std::vector<Vec3> points = UniformPoints(5, 100);
  grid.Build(points.data(), points.size(), 0.1);
  EXPECT_TRUE(GridQuery(grid, Vec3(1e30, 0, 0)).empty());
  EXPECT_TRUE(GridQuery(grid, Vec3(0, -kInf, 0)).empty());
  EXPECT_TRUE(GridQuery(grid, Vec3(0, 0, std::nan(""))).empty());
  std::vector<Vec3> far = {Vec3(1e15, 0, 0), Vec3(1e15 + 0.125, 0, 0), Vec3(-1e15, 0, 0)};
  ExpectGridMatchesBruteForce(far, 0.2, {far[0], far[1], far[2], Vec3(0, 0, 0)});

  // Rebuilt empty after a non-empty pass.
  grid.Build(points.data(), 0, 0.1);
  EXPECT_TRUE(GridQuery(grid, points[0]).empty());

  EXPECT_THROW(grid.Build(points.data(), points.size(), -1), std::invalid_argument);
  EXPECT_THROW(grid.Build(points.data(), points.size(), kInf), std::invalid_argument);
}

TEST(PointGridTest, RebuildReusesStorageAndMatchesAFreshGrid) {
  const std::vector<Vec3> a = UniformPoints(6, 30000), b = ClusteredPoints(7, 5000);
  PointGrid reused, fresh;
  reused.Build(a.data(), a.size(), 0.02);
  reused.Build(b.data(), b.size(), 0.01);
  fresh.Build(b.data(), b.size(), 0.01);
  for (const Vec3& x : GridQueryPoints(b, 0.01, 8, 300)) EXPECT_EQ(GridQuery(reused, x), GridQuery(fresh, x));
  EXPECT_GT(reused.MemoryBytes(), b.size() * (sizeof(Vec3) + sizeof(uint32_t)));
}

TEST(PointGridTest, VisitOrderIndependentOfThreadCount) {
  const std::vector<Vec3> points = ClusteredPoints(9, 100000);  // above the parallel key threshold
  const double r = 0.01;
  std::vector<std::vector<uint32_t>> results[2];
  for (const int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
    PointGrid grid;
    grid.Build(points.data(), points.size(), r);
    for (const Vec3& x : GridQueryPoints(points, r, 10, 500))
      results[threads - 1].push_back(GridQuery(grid, x));
  }
  EXPECT_EQ(results[0], results[1]);  // the same order, not only the same sets
}

// BoxBvh -------------------------------------------------------------------

std::vector<Bounds3> SphereBoxes(const std::vector<Vec3>& centers, double r) {
  std::vector<Bounds3> boxes(centers.size());
  for (size_t i = 0; i < centers.size(); ++i)
    boxes[i] = {centers[i] - Vec3(r, r, r), centers[i] + Vec3(r, r, r)};
  return boxes;
}

struct TestSegment {
  Vec3 origin, dir;
  double t_max;
};

// Segments crossing [-1, 1]^3 from outside and from inside, unit and
// non-unit directions, t_max finite and infinite, some axis-parallel.
std::vector<TestSegment> RandomSegments(uint64_t seed, int count) {
  Rng rng(seed, 2, 0);
  std::vector<TestSegment> segments;
  for (int i = 0; i < count; ++i) {
    TestSegment s;
    s.origin = i % 2 ? UniformIn(rng, {-1, -1, -1}, {1, 1, 1}) : UniformDirection(rng) * 1.8;
    const Vec3 target = UniformIn(rng, {-0.5, -0.5, -0.5}, {0.5, 0.5, 0.5});
    s.dir = i % 2 ? UniformDirection(rng) * (0.1 + 3 * rng.Uniform()) : target - s.origin;
    if (i % 7 == 3) s.dir[rng.UniformInt(3)] = 0;
    if (i % 11 == 5) s.dir = Vec3(0, 0, rng.Uniform() < 0.5 ? -1 : 1);
    s.t_max = i % 3 == 0 ? kInf : 0.2 + 2 * rng.Uniform();
    segments.push_back(s);
  }
  return segments;
}

std::vector<uint32_t> BvhSegment(const BoxBvh& bvh, const TestSegment& s) {
  std::vector<uint32_t> out;
  bvh.QuerySegment(s.origin, s.dir, s.t_max, [&](uint32_t i) { out.push_back(i); });
  return out;
}

std::vector<uint32_t> BvhPoint(const BoxBvh& bvh, const Vec3& x) {
  std::vector<uint32_t> out;
  bvh.QueryPoint(x, [&](uint32_t i) { out.push_back(i); });
  return out;
}

// The boxes as the BVH stores them, for the brute-force loops.
class RoundedBoxes {
 public:
  explicit RoundedBoxes(const std::vector<Bounds3>& boxes) {
    for (const Bounds3& b : boxes) boxes_.push_back(BoxBvh::RoundOutward(b));
  }
  const std::vector<BoxBvh::FloatBox>& boxes() const { return boxes_; }

 private:
  std::vector<BoxBvh::FloatBox> boxes_;
};

std::vector<uint32_t> BruteSegment(const RoundedBoxes& rounded, const TestSegment& s) {
  const BoxBvh::Segment segment = BoxBvh::MakeSegment(s.origin, s.dir, s.t_max);
  const std::vector<BoxBvh::FloatBox>& boxes = rounded.boxes();
  std::vector<uint32_t> out;
  for (size_t i = 0; i < boxes.size(); ++i) {
    if (BoxBvh::Overlaps(boxes[i], segment)) out.push_back(static_cast<uint32_t>(i));
  }
  return out;
}

std::vector<uint32_t> BrutePoint(const RoundedBoxes& rounded, const Vec3& x) {
  const std::vector<BoxBvh::FloatBox>& boxes = rounded.boxes();
  std::vector<uint32_t> out;
  for (size_t i = 0; i < boxes.size(); ++i) {
    if (BoxBvh::Contains(boxes[i], x)) out.push_back(static_cast<uint32_t>(i));
  }
  return out;
}

// Tree invariants: depth-first layout, leaves of <= 4 boxes, each box in
// exactly one leaf, every node containing its children.
void ExpectWellFormed(const BoxBvh& bvh) {
  const auto nodes = bvh.nodes();
  const auto prims = bvh.prims();
  std::vector<int> seen(prims.size(), 0);
  auto contains = [](const BoxBvh::FloatBox& outer, const BoxBvh::FloatBox& inner) {
    for (int k = 0; k < 3; ++k) {
      if (!(outer.lo[k] <= inner.lo[k] && inner.hi[k] <= outer.hi[k])) return false;
    }
    return true;
  };
  int bad = 0;
  for (size_t i = 0; i < nodes.size(); ++i) {
    const BoxBvh::Node& n = nodes[i];
    if (n.count == 0) {
      bad += !(n.offset > i + 1 && n.offset < nodes.size());
      bad += !contains(n.box, nodes[i + 1].box) || !contains(n.box, nodes[n.offset].box);
    } else {
      bad += n.count > BoxBvh::kMaxLeafSize || n.offset + n.count > prims.size();
      for (uint32_t p = n.offset; p < n.offset + n.count && p < prims.size(); ++p) {
        ++seen[p];
        bad += !contains(n.box, prims[p].box);
      }
    }
  }
  EXPECT_EQ(bad, 0);
  EXPECT_EQ(std::count(seen.begin(), seen.end(), 1), static_cast<ptrdiff_t>(prims.size()));
  std::vector<uint32_t> ids;
  for (const BoxBvh::Prim& p : prims) ids.push_back(p.index);
  ids = Sorted(ids);
  for (size_t i = 0; i < ids.size(); ++i) ASSERT_EQ(ids[i], i);
}

size_t ExpectBvhMatchesBruteForce(const std::vector<Bounds3>& boxes,
                                  const std::vector<TestSegment>& segments) {
  BoxBvh bvh;
  bvh.Build(boxes.data(), boxes.size());
  ExpectWellFormed(bvh);
  const RoundedBoxes rounded(boxes);
  size_t found = 0;
  for (const TestSegment& s : segments) {
    const std::vector<uint32_t> got = Sorted(BvhSegment(bvh, s));
    EXPECT_TRUE(std::adjacent_find(got.begin(), got.end()) == got.end()) << "duplicate visit";
    EXPECT_EQ(got, BruteSegment(rounded, s));
    const std::vector<uint32_t> at_origin = Sorted(BvhPoint(bvh, s.origin));
    EXPECT_EQ(at_origin, BrutePoint(rounded, s.origin));
    // Boxes containing the origin meet every segment from it.
    EXPECT_TRUE(std::includes(got.begin(), got.end(), at_origin.begin(), at_origin.end()));
    found += got.size();
  }
  return found;
}

TEST(BoxBvhTest, UniformSpheresMatchBruteForce) {
  const std::vector<Vec3> centers = UniformPoints(21, 20000);
  for (const double r : {0.005, 0.03}) {
    EXPECT_GT(ExpectBvhMatchesBruteForce(SphereBoxes(centers, r), RandomSegments(22, 400)), 100u);
  }
}

TEST(BoxBvhTest, ClusteredDuplicatedBoxesOfMixedSizesMatchBruteForce) {
  const std::vector<Vec3> centers = ClusteredPoints(23, 20000);
  std::vector<Bounds3> boxes = SphereBoxes(centers, 0.002);
  Rng rng(24, 0, 0);
  for (Bounds3& b : boxes) {
    if (rng.UniformInt(20) == 0) b.hi = b.hi + UniformIn(rng, {0, 0, 0}, {0.5, 0.5, 0.5});  // a long one
    if (rng.UniformInt(20) == 0) b.hi = b.lo;                                               // zero size
  }
  EXPECT_GT(ExpectBvhMatchesBruteForce(boxes, RandomSegments(25, 400)), 400u);
}

// Integer-lattice cubes (exact in float) against axis-parallel segments
// sliding along their faces and edges: closed slabs, checked against the
// interval overlap written out per axis.
TEST(BoxBvhTest, AxisParallelSegmentsOnBoxFacesAndZeroDirections) {
  std::vector<Bounds3> boxes;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) {
      for (int k = 0; k < 6; ++k) boxes.push_back({Vec3(i, j, k), Vec3(i + 1, j + 1, k + 1)});
    }
  }
  boxes.push_back({Vec3(2.5, 2.5, 2.5), Vec3(2.5, 2.5, 2.5)});  // a point
  BoxBvh bvh;
  bvh.Build(boxes.data(), boxes.size());
  ExpectWellFormed(bvh);
  const RoundedBoxes rounded(boxes);
  const double zeros[2] = {0.0, -0.0};
  Rng rng(26, 0, 0);
  int checked = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int axis = trial % 3;
    TestSegment s;
    // Off-axis coordinates on lattice planes (faces, edges) or at halves.
    for (int k = 0; k < 3; ++k) s.origin[k] = 0.5 * rng.UniformInt(13);
    s.origin[axis] = -1 + 8 * rng.Uniform();
    if (trial % 5 == 0) s.origin[axis] = rng.UniformInt(7);  // origin on a face, too
    for (int k = 0; k < 3; ++k) s.dir[k] = zeros[rng.UniformInt(2)];
    s.dir[axis] = rng.Uniform() < 0.5 ? -2.0 : 0.5;
    s.t_max = trial % 4 == 0 ? kInf : 4 * rng.Uniform();
    if (trial % 9 == 0) s.t_max = 0;
    std::vector<uint32_t> expected;
    const double a = s.origin[axis], b = s.t_max == kInf ? (s.dir[axis] > 0 ? kInf : -kInf)
                                                         : s.origin[axis] + s.t_max * s.dir[axis];
    for (size_t i = 0; i < boxes.size(); ++i) {
      bool hit = std::min(a, b) <= boxes[i].hi[axis] && std::max(a, b) >= boxes[i].lo[axis];
      for (int k = 0; k < 3; ++k) {
        if (k != axis) hit = hit && s.origin[k] >= boxes[i].lo[k] && s.origin[k] <= boxes[i].hi[k];
      }
      if (hit) expected.push_back(static_cast<uint32_t>(i));
    }
    EXPECT_EQ(Sorted(BvhSegment(bvh, s)), expected) << "trial " << trial;
    EXPECT_EQ(expected, BruteSegment(rounded, s));
    checked += !expected.empty();
  }
  EXPECT_GT(checked, 100);
  // The zero direction is the point query, on faces, edges and corners too.
  for (int trial = 0; trial < 200; ++trial) {
    const Vec3 x(0.5 * rng.UniformInt(14) - 0.5, 0.5 * rng.UniformInt(14) - 0.5,
                 0.5 * rng.UniformInt(14) - 0.5);
    const TestSegment s{x, Vec3(zeros[trial % 2], 0, zeros[(trial / 2) % 2]), trial % 3 ? kInf : 1.0};
    EXPECT_EQ(Sorted(BvhSegment(bvh, s)), Sorted(BvhPoint(bvh, x)));
    EXPECT_EQ(Sorted(BvhPoint(bvh, x)), BrutePoint(rounded, x));
  }
  EXPECT_EQ(BvhPoint(bvh, Vec3(1, 1, 1)).size(), 8u);  // a lattice corner: 8 cubes
  EXPECT_EQ(Sorted(BvhPoint(bvh, Vec3(2.5, 2.5, 2.5))), (std::vector<uint32_t>{2 * 36 + 2 * 6 + 2, 216}));
}

// The float boxes contain the double boxes, and the segment test is
// conservative: a box that the segment crosses by a clear margin in exact
// arithmetic is always reported, one it misses by a clear margin never.
TEST(BoxBvhTest, ConservativeAgainstAnExactReference) {
  Rng rng(27, 0, 0);
  std::vector<Bounds3> boxes;
  for (int i = 0; i < 5000; ++i) {
    const Vec3 c = UniformIn(rng, {-1, -1, -1}, {1, 1, 1}), h = UniformIn(rng, {0, 0, 0}, {0.02, 0.02, 0.02});
    boxes.push_back({c - h, c + h});
    const BoxBvh::FloatBox f = BoxBvh::RoundOutward(boxes.back());
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(f.lo[k] <= boxes.back().lo[k] && f.hi[k] >= boxes.back().hi[k]);
  }
  BoxBvh bvh;
  bvh.Build(boxes.data(), boxes.size());
  int sure_hits = 0;
  for (const TestSegment& s : RandomSegments(28, 300)) {
    const std::vector<uint32_t> got = Sorted(BvhSegment(bvh, s));
    for (size_t i = 0; i < boxes.size(); ++i) {
      // Exact-ish clipping in long double against the box grown or shrunk.
      auto overlaps = [&](long double grow) {
        long double t0 = 0, t1 = s.t_max;
        for (int k = 0; k < 3; ++k) {
          const long double lo = boxes[i].lo[k] - grow, hi = boxes[i].hi[k] + grow, o = s.origin[k],
                            d = s.dir[k];
          if (d == 0) {
            if (o < lo || o > hi) return false;
            continue;
          }
          long double a = (lo - o) / d, b = (hi - o) / d;
          if (a > b) std::swap(a, b);
          t0 = std::max(t0, a);
          t1 = std::min(t1, b);
        }
        return t0 <= t1;
      };
      const bool reported = std::binary_search(got.begin(), got.end(), static_cast<uint32_t>(i));
      if (overlaps(-1e-9L)) {
        EXPECT_TRUE(reported) << "missed box " << i;
        ++sure_hits;
      }
      if (!overlaps(1e-6L)) {
        EXPECT_FALSE(reported) << "spurious box " << i;
      }
    }
  }
  EXPECT_GT(sure_hits, 100);
}

TEST(BoxBvhTest, DegenerateInputs) {
  BoxBvh bvh;
  bvh.Build(nullptr, 0);
  EXPECT_TRUE(bvh.nodes().empty());
  EXPECT_TRUE(BvhSegment(bvh, {Vec3(), Vec3(1, 0, 0), kInf}).empty());
  EXPECT_TRUE(BvhPoint(bvh, Vec3()).empty());

  const std::vector<Bounds3> one = {{Vec3(0, 0, 0), Vec3(1, 2, 3)}};
  bvh.Build(one.data(), one.size());
  ASSERT_EQ(bvh.nodes().size(), 1u);
  EXPECT_EQ(bvh.nodes()[0].count, 1u);
  EXPECT_EQ(BvhSegment(bvh, {Vec3(-1, 1, 1), Vec3(1, 0, 0), kInf}), std::vector<uint32_t>{0});
  EXPECT_EQ(BvhSegment(bvh, {Vec3(-1, 1, 1), Vec3(1, 0, 0), 0.999}), std::vector<uint32_t>{});
  EXPECT_EQ(BvhSegment(bvh, {Vec3(-1, 1, 1), Vec3(1, 0, 0), 1.0}), std::vector<uint32_t>{0});  // touching
  EXPECT_EQ(BvhSegment(bvh, {Vec3(0.5, 1, 1), Vec3(0, 0, 1), 0}), std::vector<uint32_t>{0});   // inside
  EXPECT_EQ(BvhSegment(bvh, {Vec3(-1, 1, 1), Vec3(-1, 0, 0), kInf}), std::vector<uint32_t>{});
  EXPECT_EQ(BvhSegment(bvh, {Vec3(0.5, 1, 1), Vec3(1, 0, 0), -1}), std::vector<uint32_t>{});

  // All boxes identical: the index range is halved down to leaves of 4.
  const std::vector<Bounds3> same(1001, Bounds3{Vec3(0.1, 0.2, 0.3), Vec3(0.4, 0.5, 0.6)});
  bvh.Build(same.data(), same.size());
  ExpectWellFormed(bvh);
  EXPECT_EQ(BvhSegment(bvh, {Vec3(0, 0, 0), Vec3(1, 1, 1), kInf}).size(), 1001u);
  EXPECT_EQ(BvhPoint(bvh, Vec3(0.25, 0.35, 0.45)).size(), 1001u);
  EXPECT_TRUE(BvhSegment(bvh, {Vec3(0, 0, 0), Vec3(-1, 1, 1), kInf}).empty());

  // Zero-size boxes: points, some exact in float, some not; on a line
  // (a flat node: SAH measures perimeters there).
  std::vector<Bounds3> points;
  for (int i = 0; i < 500; ++i) {
    const Vec3 p(i * (i % 2 ? 0.1 : 0.25), 1, 1);
    points.push_back({p, p});
  }
  bvh.Build(points.data(), points.size());
  ExpectWellFormed(bvh);
  EXPECT_EQ(BvhSegment(bvh, {Vec3(-1, 1, 1), Vec3(1, 0, 0), kInf}).size(), 500u);
  // Across the line at x = 0.5 (point 2, and 5 if 5 * 0.1 rounds to 0.5).
  const TestSegment across{Vec3(0.5, 0, 1), Vec3(0, 1, 0), 2};
  const std::vector<uint32_t> at_half = Sorted(BvhSegment(bvh, across));
  const RoundedBoxes rounded_points(points);
  EXPECT_EQ(at_half, BruteSegment(rounded_points, across));
  EXPECT_TRUE(std::binary_search(at_half.begin(), at_half.end(), 2u));
  EXPECT_EQ(Sorted(BvhPoint(bvh, Vec3(0.5, 1, 1))), at_half);
  EXPECT_TRUE(BvhPoint(bvh, Vec3(0.5, 1, std::nextafter(1.0, 2.0))).empty());
  for (const TestSegment& s : RandomSegments(29, 100)) {
    EXPECT_EQ(Sorted(BvhSegment(bvh, s)), BruteSegment(rounded_points, s));
  }

  // Rebuilt smaller after a larger pass.
  bvh.Build(one.data(), one.size());
  EXPECT_EQ(bvh.size(), 1u);
  EXPECT_EQ(BvhPoint(bvh, Vec3(0.5, 0.5, 0.5)), std::vector<uint32_t>{0});
}

// Above the parallel-build threshold: the node and box arrays are bitwise
// the same for 1 and 2 threads, and queries still match brute force.
TEST(BoxBvhTest, ParallelBuildIndependentOfThreadCount) {
  std::vector<Vec3> centers = ClusteredPoints(30, 150000);
  const std::vector<Vec3> uniform = UniformPoints(31, 100000);
  centers.insert(centers.end(), uniform.begin(), uniform.end());
  const std::vector<Bounds3> boxes = SphereBoxes(centers, 0.01);
  BoxBvh bvh[2];
  for (const int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
    bvh[threads - 1].Build(boxes.data(), boxes.size());
  }
  ASSERT_EQ(bvh[0].nodes().size(), bvh[1].nodes().size());
  ASSERT_EQ(bvh[0].prims().size(), boxes.size());
  EXPECT_EQ(std::memcmp(bvh[0].nodes().data(), bvh[1].nodes().data(), bvh[0].nodes().size_bytes()), 0);
  EXPECT_EQ(std::memcmp(bvh[0].prims().data(), bvh[1].prims().data(), bvh[0].prims().size_bytes()), 0);
  ExpectWellFormed(bvh[1]);
  const RoundedBoxes rounded(boxes);
  for (const TestSegment& s : RandomSegments(32, 40)) {
    const std::vector<uint32_t> got = BvhSegment(bvh[1], s);
    EXPECT_EQ(got, BvhSegment(bvh[0], s));  // the same order
    EXPECT_EQ(Sorted(got), BruteSegment(rounded, s));
  }
  EXPECT_GT(bvh[0].MemoryBytes(), boxes.size() * sizeof(BoxBvh::Prim));
}

}  // namespace
}  // namespace haze
