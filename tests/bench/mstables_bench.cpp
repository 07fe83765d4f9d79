// Multiple-scattering tables: build time (photons per second, both source
// types) and the cost of a world-space lookup, the operation integrators
// call per camera-ray sample.
#include <benchmark/benchmark.h>

#include <vector>

#include "engine/core/rng.h"
#include "engine/core/sampling.h"
#include "mstables/table_builder.h"

namespace {

haze::TableDefinition Definition(haze::SourceType source, double albedo, double g, int64_t photons) {
  haze::TableDefinition def;
  def.source = source;
  def.albedo = albedo;
  def.g = g;
  def.min_order = 3;
  def.photons = photons;
  return def;
}

void BM_TableBuild(benchmark::State& state, haze::SourceType source, double albedo, double g) {
  const haze::TableDefinition def = Definition(source, albedo, g, state.range(0));
  for (auto _ : state) {
    haze::MsTable table = haze::BuildTable(def);
    benchmark::DoNotOptimize(table.values().data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}

BENCHMARK_CAPTURE(BM_TableBuild, point_albedo099_g0, haze::SourceType::kPoint, 0.99, 0.0)
    ->Arg(1 << 17)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_TableBuild, segment_albedo099_g0, haze::SourceType::kSegment, 0.99, 0.0)
    ->Arg(1 << 17)
    ->Unit(benchmark::kMillisecond);

void BM_TableLookup(benchmark::State& state) {
  const haze::MsTable table = haze::BuildTable(Definition(haze::SourceType::kPoint, 0.9, 0.0, 1 << 12));
  // Random points within a few mean free paths and random directions.
  std::vector<haze::Vec3> xs, ws;
  haze::Rng rng(1, 0, 0);
  for (int i = 0; i < 4096; ++i) {
    xs.push_back(haze::SampleUniformSphere({rng.Uniform(), rng.Uniform()}) * (3 * rng.Uniform()));
    ws.push_back(haze::SampleUniformSphere({rng.Uniform(), rng.Uniform()}));
  }
  const haze::Vec3 p(0.1, 0.2, 0.3), d = haze::Normalize(haze::Vec3(1, 1, 1));
  size_t i = 0;
  double sum = 0;
  for (auto _ : state) {
    sum += table.Lookup(p, d, 2.0, xs[i], ws[i]);
    i = (i + 1) & 4095;
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TableLookup);

}  // namespace
