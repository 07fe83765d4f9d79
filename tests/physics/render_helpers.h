// Helpers for analytic render tests: build a scene from JSON text, render a
// fixed number of passes with a registered integrator, and read back means
// with standard errors estimated from the film (variance over passes).
#pragma once

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <string>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "engine/graph/pipeline.h"
#include "engine/scene/scene.h"
#include "integrators/registry.h"
#include "mstables/table_set.h"

namespace haze::test {

struct Rendered {
  std::unique_ptr<Scene> scene;
  Film film;
};

inline std::unique_ptr<Scene> SceneFromJson(const std::string& text) {
  return ParseScene(nlohmann::json::parse(text), "<test scene>", HAZE_SOURCE_DIR);
}

inline Rendered Render(const std::string& scene_json, const std::string& integrator, int64_t passes,
                       const std::map<std::string, std::string>& params = {}, uint64_t seed = 7,
                       int threads = 0, int order_layers = 3) {
  Rendered r;
  r.scene = SceneFromJson(scene_json);
  const IntegratorEntry& entry = FindIntegrator(integrator);
  const IntegratorParams p = ResolveParams(entry, params);
  RenderSettings settings;
  settings.seed = seed;
  settings.layout =
      FilmLayout(r.scene->camera.width, r.scene->camera.height, order_layers, false, entry.extra_layers);
  settings.min_order = p.Int("min_order");
  settings.max_order = p.Int("max_order");
  auto integ = entry.factory(*r.scene, settings, p);
  PipelineOptions options;
  options.budget.passes = passes;
  r.film = Film(settings.layout, AccumulationBlock(options.budget));  // as render jobs accumulate
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0)
    limit =
        std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(threads));
  RunPipeline(*integ, options, r.film);
  return r;
}

/// The small table grid of the physics tests (16 x 32 x 8 x 6).
inline TableGrid SmallGrid() {
  TableGrid g;
  g.n_rho = 16;
  g.n_z = 32;
  g.n_cos = 8;
  g.n_phi = 6;
  return g;
}

struct MsRendered {
  std::unique_ptr<Scene> scene;
  std::unique_ptr<TableSet> tables;
  Film film;
};

/// Render's twin for entries that use tables: the tables stage as in
/// jobs/render_job.cpp (TableOptionsFor), with `grid` (default SmallGrid())
/// and table_photons 2^16 unless given, cached in `cache_dir`.
inline MsRendered RenderMs(const std::string& scene_json, const std::string& integrator, int64_t passes,
                           std::map<std::string, std::string> params, uint64_t seed, int order_layers,
                           const std::string& cache_dir, const TableGrid& grid = SmallGrid()) {
  MsRendered r;
  r.scene = SceneFromJson(scene_json);
  const IntegratorEntry& entry = FindIntegrator(integrator);
  if (entry.uses_ms_tables && !params.count("table_photons")) params["table_photons"] = "65536";
  const IntegratorParams p = ResolveParams(entry, params);
  RenderSettings settings;
  settings.seed = seed;
  settings.layout = FilmLayout(r.scene->camera.width, r.scene->camera.height, order_layers,
                               entry.uses_ms_tables, entry.extra_layers);
  settings.min_order = p.Int("min_order");
  settings.max_order = p.Int("max_order");
  if (entry.uses_ms_tables) {
    TableOptions options = TableOptionsFor(entry, p);
    options.grid = grid;
    TableCache cache(cache_dir);
    r.tables = std::make_unique<TableSet>(*r.scene, options, cache);
    settings.tables = r.tables.get();
  }
  auto integ = entry.factory(*r.scene, settings, p);
  PipelineOptions options;
  options.budget.passes = passes;
  r.film = Film(settings.layout, AccumulationBlock(options.budget));  // as render jobs accumulate
  RunPipeline(*integ, options, r.film);
  return r;
}

/// Mean over a pixel rectangle of one channel of a layer, and its standard
/// error: pixels are independent estimates, so Var(mean) = sum Var_i / n^2.
struct Estimate {
  double mean = 0, se = 0;
};

inline Estimate RegionMean(const Film& film, int layer, int channel, int x0, int y0, int x1, int y1) {
  Estimate e;
  double var = 0;
  int n = 0;
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      const int p = y * film.layout().width() + x;
      e.mean += film.Mean(layer, p)[channel];
      var += film.VarianceOfMean(layer, p)[channel];
      ++n;
    }
  }
  e.mean /= n;
  e.se = std::sqrt(var) / n;
  return e;
}

/// Mean of independent estimates (one per seed, say) and its standard
/// error from their spread: s / sqrt(n), s^2 the unbiased sample variance.
class SampleMean {
 public:
  void Add(double v) {
    sum_ += v;
    sum2_ += v * v;
    ++n_;
  }
  Estimate Get() const {
    const double mean = sum_ / n_;
    return {mean, n_ > 1 ? std::sqrt(std::max(0.0, (sum2_ / n_ - mean * mean) / (n_ - 1))) : 0.0};
  }

 private:
  double sum_ = 0, sum2_ = 0;
  int n_ = 0;
};

inline Estimate ImageMean(const Film& film, int layer, int channel) {
  return RegionMean(film, layer, channel, 0, 0, film.layout().width(), film.layout().height());
}

/// |estimate - expected| within k standard errors, and the test is sharp:
/// the standard error is below `max_rel_se` of the expected value.
inline void ExpectAgrees(const Estimate& e, double expected, const std::string& what, double k = 4.0,
                         double max_rel_se = 0.02) {
  EXPECT_LT(e.se, max_rel_se * std::abs(expected) + 1e-12) << what << ": too noisy to be a test";
  EXPECT_NEAR(e.mean, expected, k * e.se + 1e-12)
      << what << ": mean " << e.mean << " +- " << e.se << ", expected " << expected;
}

/// Compares render A's layer la against render B's layer lb over blocks of
/// block x block pixels: each block mean differs by at most z combined
/// standard errors (z = 4.2 keeps a suite of a few hundred comparisons at a
/// family-wise false-alarm rate below 1%, Sidak).
inline void ExpectLayersAgree(const Film& a, int la, const Film& b, int lb, const std::string& what,
                              int block = 4, double z = 4.2) {
  const int w = a.layout().width(), h = a.layout().height();
  ASSERT_EQ(w, b.layout().width());
  ASSERT_EQ(h, b.layout().height());
  for (int by = 0; by < h; by += block) {
    for (int bx = 0; bx < w; bx += block) {
      for (int c = 0; c < 3; ++c) {
        const int x1 = std::min(w, bx + block), y1 = std::min(h, by + block);
        const Estimate ea = RegionMean(a, la, c, bx, by, x1, y1);
        const Estimate eb = RegionMean(b, lb, c, bx, by, x1, y1);
        const double se = std::hypot(ea.se, eb.se);
        EXPECT_NEAR(ea.mean, eb.mean, z * se + 1e-9)
            << what << " block (" << bx << "," << by << ") channel " << c;
      }
    }
  }
}

}  // namespace haze::test
