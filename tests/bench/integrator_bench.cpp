// Integrator throughput: camera samples (pixels x passes) per second on the
// quick-start scenes, single-threaded (one whole-image tile per pass), so
// ratios between integrators, between scenes and against the raw ray rate
// (ray_bench.cpp) are comparable within one run. Light passes and the
// serial splat merge are part of the measured pass.
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "engine/scene/scene.h"
#include "integrators/registry.h"

namespace {

void BM_Samples(benchmark::State& state, const std::string& integrator_name, const std::string& scene_name) {
  const auto scene =
      haze::LoadScene(std::string(HAZE_SOURCE_DIR) + "/configs/scenes/" + scene_name + ".json");
  const haze::IntegratorEntry& entry = haze::FindIntegrator(integrator_name);
  const haze::IntegratorParams params = haze::ResolveParams(entry, {});
  haze::RenderSettings settings;
  settings.layout = haze::FilmLayout(scene->camera.width, scene->camera.height, 3);
  settings.tile_size = std::max(settings.layout.width(), settings.layout.height());
  auto integrator = entry.factory(*scene, settings, params);
  auto pass_state = integrator->CreatePassState();
  haze::PassImage image(settings.layout);
  const haze::Tile whole{0, 0, settings.layout.width(), settings.layout.height(), 0};
  int64_t pass = 0;
  for (auto _ : state) {
    if (integrator->HasLightPass()) integrator->LightPass(pass, pass_state.get());
    integrator->RenderTile(whole, pass, pass_state.get(), image);
    integrator->FinishPass(pass, pass_state.get(), image);
    ++pass;
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * settings.layout.num_pixels());
}

#define HAZE_SAMPLES_BENCH(integrator, scene)                                                        \
  BENCHMARK_CAPTURE(BM_Samples, integrator##_##scene, std::string(#integrator), std::string(#scene)) \
      ->Unit(benchmark::kMillisecond)

HAZE_SAMPLES_BENCH(volpath, translucent_sphere);
HAZE_SAMPLES_BENCH(volpath, translucent_sphere_glass);
HAZE_SAMPLES_BENCH(volpath, cornell_box_medium);
// bdpt on the glass sphere: under the area light (where volpath also works)
// and under a point light (where only bdpt does).
HAZE_SAMPLES_BENCH(bdpt, translucent_sphere_glass);
HAZE_SAMPLES_BENCH(bdpt, translucent_sphere_glass_point);
HAZE_SAMPLES_BENCH(lighttrace, translucent_sphere);

}  // namespace
