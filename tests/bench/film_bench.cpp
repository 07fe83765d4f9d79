// Cost of accumulating one pass into the film (engine/film/film.cpp, the
// pipeline's serial accumulate node), exact sums (per pass, and in blocks of
// 16 passes) against the plain double sum and sum of squares they replaced
// (kept here as the baseline loop).
// The pass: 128 x 128, orders 0..2 + 3plus + ms, every pixel lit in color,
// orders spread over the order layers as a high-albedo medium spreads them
// (so most order-layer values are zero, as in real passes).
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "engine/film/film.h"

namespace haze {
namespace {

const FilmLayout kLayout(128, 128, 3, true);

const PassImage& SomePass() {
  static const PassImage pass = [] {
    PassImage p(kLayout);
    std::mt19937 rng(5);
    std::lognormal_distribution<double> value(-2, 1.5);
    std::discrete_distribution<int> order({5, 20, 15, 60});
    for (int px = 0; px < kLayout.num_pixels(); ++px) {
      p.AddContribution(px, order(rng), RGB(value(rng), value(rng), value(rng)));
      if (rng() % 2) p.AddTableContribution(px, RGB(value(rng)));
    }
    return p;
  }();
  return pass;
}

// Arg: the accumulation block (1: every pass into the exact sums; 16: what
// jobs of >= 1024 passes use, RenderAccumulationBlock).
void BM_FilmAddPassExact(benchmark::State& state) {
  const PassImage& pass = SomePass();
  Film film(kLayout, state.range(0));
  int64_t index = 0;
  for (auto _ : state) {
    film.AddPass(pass, index++);
    benchmark::ClobberMemory();
  }
  state.counters["values"] = double(kLayout.num_layers()) * kLayout.num_pixels() * 3;
}
BENCHMARK(BM_FilmAddPassExact)->Arg(1)->Arg(16)->Unit(benchmark::kMicrosecond);

// The order-dependent double accumulation films used before exact sums.
void BM_FilmAddPassDoubleBaseline(benchmark::State& state) {
  const PassImage& pass = SomePass();
  const size_t n = size_t(kLayout.num_layers()) * size_t(kLayout.num_pixels()) * 3;
  std::vector<double> sum(n, 0.0), sum_sq(n, 0.0);
  for (auto _ : state) {
    const float* v = pass.Layer(0);
    for (size_t i = 0; i < n; ++i) {
      const double x = v[i];
      sum[i] += x;
      sum_sq[i] += x * x;
    }
    benchmark::ClobberMemory();
  }
  benchmark::DoNotOptimize(sum.data());
}
BENCHMARK(BM_FilmAddPassDoubleBaseline)->Unit(benchmark::kMicrosecond);

void BM_FilmMerge(benchmark::State& state) {
  Film a(kLayout), b(kLayout);
  a.AddPass(SomePass());
  b.AddPass(SomePass());
  for (auto _ : state) {
    a.Merge(b);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_FilmMerge)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace haze
