// Cost of one Accel::ClosestBoundary query (nearest surface point of a
// medium's boundary), for an analytic sphere and for triangle meshes: a box
// (12 triangles) and a tessellated sphere (960 triangles). Each iteration is
// one query, so the reported time is the time per query. The query points
// are uniform in a cube twice the shape's size, half inside the shape.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "engine/scene/accel.h"
#include "engine/scene/shapes.h"
#include "tests/common/test_shapes.h"

namespace haze {
namespace {

using test::MakeUvSphereMesh;

constexpr int kPointCount = 1 << 12;  // a power of two: the index wraps by masking

// Uniform in [-1.25, 1.25]^3 around shapes of size ~[-1, 1]^3.
const std::vector<Vec3>& QueryPoints() {
  static const std::vector<Vec3> points = [] {
    std::mt19937_64 rng(2024);
    std::uniform_real_distribution<double> u(-1.25, 1.25);
    std::vector<Vec3> p(kPointCount);
    for (Vec3& x : p) x = {u(rng), u(rng), u(rng)};
    return p;
  }();
  return points;
}

void RunQueries(benchmark::State& state, const Accel& accel) {
  const std::vector<Vec3>& points = QueryPoints();
  size_t i = 0;
  double total = 0;
  for (auto _ : state) {
    BoundaryPoint b;
    accel.ClosestBoundary(points[i++ & (kPointCount - 1)], -1, &b);
    benchmark::DoNotOptimize(b);
    total += b.distance;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["mean_distance"] = total / static_cast<double>(state.iterations());
}

void BM_ClosestBoundarySphere(benchmark::State& state) {
  Shape sphere;
  sphere.type = ShapeType::kSphere;
  sphere.closed = true;
  sphere.radius = 1;
  static const Accel accel({sphere});
  RunQueries(state, accel);
}
BENCHMARK(BM_ClosestBoundarySphere);

// Arg 0: a box; arg 1: the tessellated sphere.
void BM_ClosestBoundaryMesh(benchmark::State& state) {
  static const Accel box({MakeBox({-1, -1, -1}, {1, 1, 1})});
  static const Accel sphere({MakeUvSphereMesh({0, 0, 0}, 1, 16, 32)});
  const Accel& accel = state.range(0) ? sphere : box;
  state.counters["triangles"] = state.range(0) ? 2 * 32 * 15 : 12;
  RunQueries(state, accel);
}
BENCHMARK(BM_ClosestBoundaryMesh)->Arg(0)->Arg(1);

}  // namespace
}  // namespace haze
