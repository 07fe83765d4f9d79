// Cost of the table part's per-sample estimate (EstimateMsSegment: one MIS
// sample along a camera segment, its boundary query and lookups) per
// ms_boundary mode, for a glass sphere (analytic boundary, Fresnel gain in
// halfspace) and an index-matched box (12-triangle mesh: an Embree point
// query per camera segment, shared by its VRLs), with the plane nearest x
// or the one through the source's entry point (vrl_ms's k = 0 VRLs entering
// through the surface; it needs x's nearest boundary too). The issue's
// bound: a mode
// costs at most 1.5x `none`; compare the rows of one run (ratios, not
// times).
#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/scene/scene.h"
#include "integrators/vrl/vrl_ms_gather.h"
#include "mstables/table_set.h"

namespace haze {
namespace {

std::string SceneJson(bool box) {
  nlohmann::json j = {
      {"description", "ms_boundary benchmark"},
      {"camera", {{"eye", {0, 0, 5}}, {"target", {0, 0, 0}}, {"fov", 30}, {"resolution", {8, 8}}}},
      {"media", {{{"name", "milk"}, {"sigma_t", 4}, {"albedo", 0.95}, {"g", 0.3}}}},
      {"materials",
       {{{"name", "glass"}, {"type", "dielectric"}, {"ior", 1.5}}, {{"name", "matched"}, {"type", "null"}}}},
      {"lights", {{{"type", "directional"}, {"direction", {0, -1, 0}}, {"irradiance", 1}}}}};
  if (box)
    j["shapes"] = {{{"type", "box"},
                    {"material", "matched"},
                    {"medium", "milk"},
                    {"min", {-1, -1, -1}},
                    {"max", {1, 1, 1}}}};
  else
    j["shapes"] = {{{"type", "sphere"},
                    {"material", "glass"},
                    {"medium", "milk"},
                    {"center", {0, 0, 0}},
                    {"radius", 1}}};
  return j.dump();
}

struct Fixture {
  std::unique_ptr<Scene> scene;
  std::unique_ptr<TableSet> tables;
};

Fixture& Get(bool box) {
  static Fixture fixtures[2];
  Fixture& f = fixtures[box ? 1 : 0];
  if (!f.scene) {
    f.scene = ParseScene(nlohmann::json::parse(SceneJson(box)), "<bench>", HAZE_SOURCE_DIR);
    const std::string dir = (std::filesystem::temp_directory_path() / "haze-bench-ms-boundary").string();
    TableCache cache(dir);
    TableOptions options;
    options.photons = 1 << 15;
    options.halfspace_gains = true;
    f.tables = std::make_unique<TableSet>(*f.scene, options, cache);
  }
  return f;
}

// As in the gather: every camera segment meets many VRLs (here 256), and
// meshes prepare the segment's boundary planes once (timed with it).
constexpr int kVrlsPerSegment = 256;
constexpr int kSegments = 16;

struct Source {
  Vec3 p, w;
  double u1, u2, u3;
};
struct CameraSegment {
  Vec3 o, d;
};

void BM_MsSegmentEstimate(benchmark::State& state) {
  const bool box = state.range(0) == 1;
  const auto mode = static_cast<MsBoundary>(state.range(1));
  const bool own_plane = state.range(2) == 1;
  Fixture& f = Get(box);
  const std::vector<MsMediumTables> tables = CollectSegmentTables(*f.scene, *f.tables, 3, mode);
  // Sources entering at the top, camera segments from inner points.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Source> sources(kVrlsPerSegment);
  for (Source& s : sources) {
    const double a = 2 * kPi * u(rng), r = 0.6 * std::sqrt(u(rng));
    s.p = Vec3(r * std::cos(a), 0.7, r * std::sin(a));
    s.w = Normalize(Vec3(u(rng) - 0.5, -1, u(rng) - 0.5));
    s.u1 = u(rng);
    s.u2 = u(rng);
    s.u3 = u(rng);
  }
  std::vector<CameraSegment> segments(kSegments);
  for (CameraSegment& c : segments) {
    c.o = Vec3(0.8 * (u(rng) - 0.5), 0.8 * (u(rng) - 0.5), 0.7);
    c.d = Normalize(Vec3(u(rng) - 0.5, u(rng) - 0.5, -1));
  }
  constexpr double kChord = 1.2, kTmax = 1.3;  // 4.8 and 5.2 mean free paths
  size_t i = 0, k = 0;
  SegmentBoundaries boundaries;
  RGB sum;
  for (auto _ : state) {
    const CameraSegment& c = segments[k];
    if (i == 0) PrepareSegmentBoundaries(tables[0].boundary, c.o, c.d, kTmax, &boundaries);
    const Source& s = sources[i];
    const SourcePlane plane{s.p, Vec3(0, 1, 0), 0};  // the sources enter through the top
    sum += EstimateMsSegment(tables[0], s.p, s.w, kChord, RGB(1), c.o, c.d, kTmax, s.u1, s.u2, s.u3,
                             &boundaries, own_plane ? &plane : nullptr);
    if (++i == kVrlsPerSegment) {
      i = 0;
      k = (k + 1) % kSegments;
    }
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations());
  const char* mode_name = mode == MsBoundary::kNone    ? "none"
                          : mode == MsBoundary::kImage ? "image"
                                                       : "halfspace";
  state.SetLabel(std::string(box ? "box mesh, " : "glass sphere, ") + mode_name +
                 (own_plane ? ", source plane" : ", nearest plane"));
}
BENCHMARK(BM_MsSegmentEstimate)->ArgsProduct({{0, 1}, {0, 1, 2}, {0, 1}});

}  // namespace
}  // namespace haze
