// volpath throughput: camera samples per second on the quick-start scenes,
// single-threaded (one tile loop), so ratios between scenes and against the
// raw ray rate (ray_bench.cpp) are comparable within one run.
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "engine/core/rng.h"
#include "engine/scene/scene.h"
#include "integrators/registry.h"

namespace {

void BM_VolPathSamples(benchmark::State& state, const std::string& scene_name) {
  const auto scene =
      haze::LoadScene(std::string(HAZE_SOURCE_DIR) + "/configs/scenes/" + scene_name + ".json");
  const haze::IntegratorEntry& entry = haze::FindIntegrator("volpath");
  const haze::IntegratorParams params = haze::ResolveParams(entry, {});
  haze::RenderSettings settings;
  settings.layout = haze::FilmLayout(scene->camera.width, scene->camera.height, 3);
  auto integrator = entry.factory(*scene, settings, params);
  haze::PassImage image(settings.layout);
  const haze::Tile whole{0, 0, settings.layout.width(), settings.layout.height()};
  int64_t pass = 0;
  for (auto _ : state) {
    integrator->RenderTile(whole, pass++, nullptr, image);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * settings.layout.num_pixels());
}

BENCHMARK_CAPTURE(BM_VolPathSamples, translucent_sphere, std::string("translucent_sphere"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_VolPathSamples, translucent_sphere_glass, std::string("translucent_sphere_glass"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_VolPathSamples, cornell_box_medium, std::string("cornell_box_medium"))
    ->Unit(benchmark::kMillisecond);

}  // namespace
