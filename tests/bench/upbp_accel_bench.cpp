// Per-pass acceleration structures of the UPBP integrator (integrators/upbp):
// PointGrid (camera points -> photon points within r) and BoxBvh (camera
// rays -> photon points as spheres of radius r, the point x beam query).
// The scene: photon points uniform in the unit sphere, r = 0.01; query
// points uniform in the sphere, query rays its chords between two uniform
// points of its surface.
//
// Read ratios, not absolute times (the machine is shared and noisy):
//  - build: BM_*Build against BM_SortBaseline at the same n (a std::sort of
//    n 64-bit keys), and BoxBvh on 1 against 2 threads (second argument);
//    rebuilds into the storage of a previous build, as passes do (the first
//    build of all also pays the page faults of fresh memory);
//  - query: BM_*Query against BM_*BruteForce on the same 2^16 points
//    (the speed-up), and per found result (ns_per_result); a brute-force
//    query over 2^20 points costs 16x the 2^16 one.
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "engine/core/rng.h"
#include "integrators/upbp/box_bvh.h"
#include "integrators/upbp/point_grid.h"

namespace haze {
namespace {

constexpr double kRadius = 0.01;
constexpr int kQueries = 4096;
constexpr int kBruteForceQueries = 256;  // the first ones of the same lists

Vec3 UniformInBall(Rng& rng) {
  for (;;) {
    const Vec3 p(2 * rng.Uniform() - 1, 2 * rng.Uniform() - 1, 2 * rng.Uniform() - 1);
    if (LengthSquared(p) <= 1) return p;
  }
}

Vec3 UniformOnSphere(Rng& rng) {
  const double z = 2 * rng.Uniform() - 1, phi = 2 * kPi * rng.Uniform();
  const double s = SafeSqrt(1 - z * z);
  return {s * std::cos(phi), s * std::sin(phi), z};
}

const std::vector<Vec3>& Photons(size_t n) {
  static std::vector<Vec3> small, large;
  std::vector<Vec3>& points = n <= (size_t{1} << 16) ? small : large;
  if (points.size() != n) {
    Rng rng(1, 0, 0);
    points.resize(n);
    for (Vec3& p : points) p = UniformInBall(rng);
  }
  return points;
}

std::vector<Bounds3> SphereBoxes(const std::vector<Vec3>& points) {
  std::vector<Bounds3> boxes(points.size());
  const Vec3 r(kRadius, kRadius, kRadius);
  for (size_t i = 0; i < points.size(); ++i) boxes[i] = {points[i] - r, points[i] + r};
  return boxes;
}

const std::vector<Vec3>& QueryPoints() {
  static const std::vector<Vec3> queries = [] {
    Rng rng(2, 0, 0);
    std::vector<Vec3> q(kQueries);
    for (Vec3& p : q) p = UniformInBall(rng);
    return q;
  }();
  return queries;
}

struct Chord {
  Vec3 origin, dir;  // t in [0, 1]
};
const std::vector<Chord>& QueryChords() {
  static const std::vector<Chord> chords = [] {
    Rng rng(3, 0, 0);
    std::vector<Chord> c(kQueries);
    for (Chord& chord : c) {
      chord.origin = UniformOnSphere(rng);
      chord.dir = UniformOnSphere(rng) - chord.origin;
    }
    return c;
  }();
  return chords;
}

void BM_SortBaseline(benchmark::State& state) {
  const size_t n = static_cast<size_t>(state.range(0));
  Rng rng(4, 0, 0);
  std::vector<uint64_t> keys(n), work(n);
  for (uint64_t& k : keys) k = rng.NextU64();
  for (auto _ : state) {
    work = keys;
    std::sort(work.begin(), work.end());
    benchmark::DoNotOptimize(work.data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_SortBaseline)->Arg(1 << 16)->Arg(1 << 20)->Unit(benchmark::kMillisecond);

void BM_PointGridBuild(benchmark::State& state) {
  const std::vector<Vec3>& points = Photons(static_cast<size_t>(state.range(0)));
  PointGrid grid;
  grid.Build(points.data(), points.size(), kRadius);  // storage as a previous pass left it
  for (auto _ : state) {
    grid.Build(points.data(), points.size(), kRadius);
    benchmark::DoNotOptimize(grid.size());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
  state.counters["bytes_per_point"] =
      static_cast<double>(grid.MemoryBytes()) / static_cast<double>(points.size());
}
BENCHMARK(BM_PointGridBuild)->Arg(1 << 16)->Arg(1 << 20)->Unit(benchmark::kMillisecond);

// Args: box count, threads.
void BM_BoxBvhBuild(benchmark::State& state) {
  const std::vector<Bounds3> boxes = SphereBoxes(Photons(static_cast<size_t>(state.range(0))));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                            static_cast<size_t>(state.range(1)));
  BoxBvh bvh;
  bvh.Build(boxes.data(), boxes.size());  // storage as a previous pass left it
  for (auto _ : state) {
    bvh.Build(boxes.data(), boxes.size());
    benchmark::DoNotOptimize(bvh.nodes().data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
  state.counters["bytes_per_box"] =
      static_cast<double>(bvh.MemoryBytes()) / static_cast<double>(boxes.size());
  state.counters["nodes_per_box"] =
      static_cast<double>(bvh.nodes().size()) / static_cast<double>(boxes.size());
}
BENCHMARK(BM_BoxBvhBuild)
    ->Args({1 << 16, 1})
    ->Args({1 << 20, 1})
    ->Args({1 << 20, 2})
    ->Unit(benchmark::kMillisecond);

void ReportQueries(benchmark::State& state, int queries_per_iteration, int64_t results) {
  const double queries = static_cast<double>(state.iterations()) * queries_per_iteration;
  state.SetItemsProcessed(state.iterations() * queries_per_iteration);
  state.counters["results_per_query"] = static_cast<double>(results) / queries;
  state.counters["ns_per_result"] = benchmark::Counter(
      static_cast<double>(results), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_PointGridQuery(benchmark::State& state) {
  const std::vector<Vec3>& points = Photons(static_cast<size_t>(state.range(0)));
  PointGrid grid;
  grid.Build(points.data(), points.size(), kRadius);
  int64_t results = 0;
  for (auto _ : state) {
    for (const Vec3& x : QueryPoints()) grid.Query(x, [&](uint32_t) { ++results; });
  }
  ReportQueries(state, kQueries, results);
}
BENCHMARK(BM_PointGridQuery)->Arg(1 << 16)->Arg(1 << 20)->Unit(benchmark::kMicrosecond);

void BM_PointGridBruteForce(benchmark::State& state) {
  const std::vector<Vec3>& points = Photons(static_cast<size_t>(state.range(0)));
  int64_t results = 0;
  for (auto _ : state) {
    for (int q = 0; q < kBruteForceQueries; ++q) {
      const Vec3& x = QueryPoints()[q];
      for (const Vec3& p : points) results += LengthSquared(p - x) <= kRadius * kRadius;
    }
  }
  ReportQueries(state, kBruteForceQueries, results);
}
BENCHMARK(BM_PointGridBruteForce)->Arg(1 << 16)->Unit(benchmark::kMillisecond);

void BM_BoxBvhQuery(benchmark::State& state) {
  const std::vector<Bounds3> boxes = SphereBoxes(Photons(static_cast<size_t>(state.range(0))));
  BoxBvh bvh;
  bvh.Build(boxes.data(), boxes.size());
  int64_t results = 0;
  for (auto _ : state) {
    for (const Chord& c : QueryChords()) bvh.QuerySegment(c.origin, c.dir, 1.0, [&](uint32_t) { ++results; });
  }
  ReportQueries(state, kQueries, results);
}
BENCHMARK(BM_BoxBvhQuery)->Arg(1 << 16)->Arg(1 << 20)->Unit(benchmark::kMillisecond);

// The same boxes, as the BVH stores them, tested one by one.
void BM_BoxBvhBruteForce(benchmark::State& state) {
  std::vector<BoxBvh::FloatBox> boxes;
  for (const Bounds3& b : SphereBoxes(Photons(static_cast<size_t>(state.range(0))))) {
    boxes.push_back(BoxBvh::RoundOutward(b));
  }
  int64_t results = 0;
  for (auto _ : state) {
    for (int q = 0; q < kBruteForceQueries; ++q) {
      const Chord& c = QueryChords()[q];
      const BoxBvh::Segment segment = BoxBvh::MakeSegment(c.origin, c.dir, 1.0);
      for (const BoxBvh::FloatBox& b : boxes) results += BoxBvh::Overlaps(b, segment);
    }
  }
  ReportQueries(state, kBruteForceQueries, results);
}
BENCHMARK(BM_BoxBvhBruteForce)->Arg(1 << 16)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace haze
