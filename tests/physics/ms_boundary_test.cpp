// Boundary-aware table lookups (integrators/common/ms_boundary.h):
// (a) the diffuse Fresnel fit against the hemispherical integral of the
//     exact Fresnel reflectance;
// (b) the half-space gain: independent of the thread count, near 1 deep
//     inside, behind glass above the index-matched one;
// (c) the image rule's geometry: zero on the extrapolated plane for
//     directions in it, between 0 and the plain lookup below it;
// (d) vrl_ms's ms layer against volpath's orders >= 3 on the wide slab of
//     configs/scenes/boundary_slab.json (lit and seen at normal incidence)
//     per mode: within 3 % (plus 4 standard errors) for halfspace and 6 %
//     for image at an index-matched boundary (`none` shown to be off, so the
//     test sees the boundary at all), and halfspace behind IOR 1.5 within
//     5 % of vrl.
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <string>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "engine/core/sampling.h"
#include "integrators/common/ms_boundary.h"
#include "mstables/table_builder.h"
#include "tests/common/temp_dir.h"
#include "tests/physics/render_helpers.h"

namespace haze::test {
namespace {

TEST(MsBoundary, DiffuseFresnelFitMatchesTheHemisphericalIntegral) {
  for (double eta : {1.0, 1.2, 1.33, 1.5, 1.8, 0.75}) {
    // F_dr = integral over the inner hemisphere of F(mu) 2 mu dmu (light
    // inside hitting the boundary), midpoint rule.
    constexpr int kSteps = 200000;
    double integral = 0;
    for (int i = 0; i < kSteps; ++i) {
      const double mu = (i + 0.5) / kSteps;
      integral += FresnelDielectric(-mu, eta) * 2 * mu / kSteps;
    }
    // The fits are good to about 0.01 (Egan and Hilgeman 1973).
    EXPECT_NEAR(DiffuseFresnelReflectance(eta), integral, 0.012) << "eta " << eta;
  }
}

HalfspaceGainDefinition GainDefinition(double eta) {
  HalfspaceGainDefinition def;
  def.albedo = 0.95;
  def.g = 0.3;
  def.eta = eta;
  def.extent = 16;
  def.photons = 1 << 15;
  return def;
}

TEST(MsBoundary, HalfspaceGainIsThreadIndependentAndNearOneDeepAtAnIndexMatchedBoundary) {
  const HalfspaceGainDefinition def = GainDefinition(1.0);
  const HalfspaceGain gain(def);
  std::unique_ptr<HalfspaceGain> serial;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    serial = std::make_unique<HalfspaceGain>(def);
  }
  EXPECT_LT(gain.relative_error(), 0.05);
  for (double depth : {0.0, 0.2, 1.0, 3.0, 8.0, 15.0})
    for (double mu : {-0.9, -0.3, 0.3, 0.9}) {
      const double g = gain.Evaluate(depth, mu);
      EXPECT_EQ(g, serial->Evaluate(depth, mu));
      // The image rule is a few per cent off near the boundary (the
      // gain's reason to exist) and right deep inside, where the image's
      // field and the escaped light are both small (2.6 diffusion lengths
      // and more: 1 / sigma_tr = 3.1 mfp here).
      EXPECT_GT(g, 0.6) << depth << " " << mu;
      EXPECT_LT(g, 1.2) << depth << " " << mu;
      if (depth == 8) {
        EXPECT_NEAR(g, 1.0, 0.05) << depth << " " << mu;
      }
    }
}

TEST(MsBoundary, HalfspaceGainBehindGlassExceedsTheIndexMatchedOne) {
  // Same photons, same image-rule field: the walks differ only after their
  // first crossing, where the glass reflects what the open boundary lets
  // out, so the dielectric's field is the open one plus what reflection
  // adds, walk by walk.
  const HalfspaceGain glass(GainDefinition(1.5)), open(GainDefinition(1.0));
  double shallow_up = 0;
  for (double depth : {0.0, 0.2, 1.0, 3.0, 8.0, 15.0})
    for (double mu : {-0.9, -0.3, 0.3, 0.9}) {
      const double g = glass.Evaluate(depth, mu);
      EXPECT_GE(g, open.Evaluate(depth, mu)) << depth << " " << mu;
      EXPECT_LT(g, 5.0) << depth << " " << mu;
      if (depth == 0.2 && mu == -0.9) shallow_up = g / open.Evaluate(depth, mu);
    }
  // Near the boundary, toward it (mu < 0): internal reflection at IOR 1.5
  // sends back a large part of the escaping light.
  EXPECT_GT(shallow_up, 1.3);
  EXPECT_THROW(HalfspaceGain(GainDefinition(0.0)), std::invalid_argument);
}

// BoundedSegmentLookup averaged over its far-end roulette (midpoints of
// 4096 equal parts of u_far).
double RouletteMean(const MsTable& table, double sigma_t, const Vec3& p, const Vec3& w, double length,
                    const Vec3& x, const Vec3& w_o, const BoundaryPoint& b, const BoundaryModel& model) {
  constexpr int kN = 4096;
  double sum = 0;
  for (int i = 0; i < kN; ++i)
    sum += BoundedSegmentLookup(table, sigma_t, p, w, length, x, w_o, MsBoundary::kImage, b, model, 0,
                                (i + 0.5) / kN);
  return sum / kN;
}

TEST(MsBoundary, ImageRuleVanishesOnTheExtrapolatedPlaneAndOnlyRemoves) {
  TableDefinition def;
  def.source = SourceType::kSegment;
  def.albedo = 0.9;
  def.g = 0.5;
  def.grid = SmallGrid();
  def.grid.extent = 12;
  def.photons = 1 << 15;
  const MsTable table = BuildTable(def);
  const double sigma_t = 2;  // world units: 0.5 per mean free path
  // Boundary plane y = 0, medium below; the source enters obliquely.
  BoundaryPoint b;
  b.n = Vec3(0, 1, 0);
  BoundaryModel model;
  model.z_b = RGB(0.3);
  const Vec3 p(0, 0, 0), w = Normalize(Vec3(0.3, -1, 0.2));
  const double length = 3;
  // On the extrapolated plane (y = z_b), toward a direction in the plane:
  // the image's field equals the source's, so the corrected field is 0.
  const Vec3 on_plane(0.4, 0.3, -0.2), tangent = Normalize(Vec3(1, 0, 0.5));
  b.p = Vec3(on_plane.x, 0, on_plane.z);
  b.distance = 0.3;
  ASSERT_GT(table.LookupSegment(p, w, length, sigma_t, on_plane, tangent), 0);
  EXPECT_NEAR(BoundedSegmentLookup(table, sigma_t, p, w, length, on_plane, tangent, MsBoundary::kImage, b,
                                   model, 0, 0.0),
              0, 1e-12);
  // Below the surface the image removes part of the field, never more, and
  // `none` is the plain lookup.
  const Vec3 w_o = Normalize(Vec3(0.2, 1, -0.3));
  for (double depth : {0.3, 1.5, 3.4}) {
    const Vec3 x(0.2, -depth, 0.1);
    b.p = Vec3(x.x, 0, x.z);
    b.distance = depth;
    const double plain = table.LookupSegment(p, w, length, sigma_t, x, w_o);
    ASSERT_GT(plain, 0);
    const double imaged = RouletteMean(table, sigma_t, p, w, length, x, w_o, b, model);
    // The same without roulette: the source's segment lookup minus its
    // mirror image's (plane y = z_b).
    const Vec3 p_image(p.x, 2 * model.z_b[0] - p.y, p.z), w_image(w.x, -w.y, w.z);
    const double direct = plain - table.LookupSegment(p_image, w_image, length, sigma_t, x, w_o);
    EXPECT_NEAR(imaged, direct, 0.01 * plain) << depth;
    const double ratio = imaged / plain;
    EXPECT_GT(ratio, 0.5) << depth;
    EXPECT_LT(ratio, 1) << depth;
    EXPECT_EQ(BoundedSegmentLookup(table, sigma_t, p, w, length, x, w_o, MsBoundary::kNone, b, model, 0, 0.0),
              plain);
  }
  // A source mirrored onto itself (lying in the extrapolated plane, x on it
  // too, w_o in it): nothing is left.
  const Vec3 in_plane_p(-1, 0.3, 0), in_plane_w(1, 0, 0), x_in(0.5, 0.3, 0.4);
  b.p = Vec3(x_in.x, 0, x_in.z);
  EXPECT_EQ(BoundedSegmentLookup(table, sigma_t, in_plane_p, in_plane_w, length, x_in, tangent,
                                 MsBoundary::kImage, b, model, 0, 0.0),
            0);
}

TEST(MsBoundary, LookupsUseTheSourcesOwnPlaneElseTheNearestBoundary) {
  const auto scene = SceneFromJson(R"({
    "description": "a medium sphere and a box outside it",
    "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov": 30, "resolution": [4, 4]},
    "media": [{"name": "milk", "sigma_t": 2, "albedo": 0.9, "g": 0}],
    "materials": [{"name": "matched", "type": "null"}, {"name": "wall", "type": "diffuse", "reflectance": 0.5}],
    "shapes": [
      {"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "matched", "medium": "milk"},
      {"type": "box", "min": [3, -1, -1], "max": [4, 1, 1], "material": "wall"}
    ],
    "lights": [{"type": "directional", "direction": [0, -1, 0], "irradiance": 1}]
  })");
  const MsBoundaryContext ctx = MakeBoundaryContext(*scene, 0, MsBoundary::kImage, nullptr);
  EXPECT_TRUE(ctx.exact);
  EXPECT_NEAR(ctx.shapes[0].z_b[0], 2.0 / (3 * 2.0), 1e-12);  // A = 1, D = 1 / (3 sigma_t)
  const Vec3 x(0.2, 0.5, 0.1);
  BoundaryPoint b;
  // A source entering at the top: the plane through its entry point that
  // keeps x at its own depth, tilted between the two normals.
  const SourcePlane top{Vec3(0, 1, 0), Vec3(0, 1, 0), 0};
  ASSERT_TRUE(BoundaryFor(ctx, &top, nullptr, x, 0, &b));
  EXPECT_EQ(b.shape, 0);
  EXPECT_NEAR(b.distance, 1 - Length(x), 1e-12);
  EXPECT_NEAR(Length(b.n), 1, 1e-12);
  EXPECT_NEAR(Dot(top.p - b.p, b.n), 0, 1e-12);  // the entry point lies on it
  EXPECT_NEAR(Dot(b.p - x, b.n), b.distance, 1e-12);
  EXPECT_GT(Dot(b.n, top.n), Dot(Normalize(x), top.n));
  EXPECT_GT(Dot(b.n, Normalize(x)), Dot(Normalize(x), top.n));
  // x at the entry point itself: the tangent plane there.
  ASSERT_TRUE(BoundaryFor(ctx, &top, nullptr, top.p, 0, &b));
  EXPECT_NEAR(b.distance, 0, 1e-12);
  EXPECT_NEAR(b.n.y, 1, 1e-12);
  // A plane on a shape that does not hold the medium is not used: the
  // nearest point of the sphere, radially out from x.
  const SourcePlane wall{Vec3(3, 0, 0), Vec3(-1, 0, 0), 1};
  ASSERT_TRUE(BoundaryFor(ctx, &wall, nullptr, x, 0, &b));
  EXPECT_EQ(b.shape, 0);
  EXPECT_NEAR(b.distance, 1 - Length(x), 1e-12);
  EXPECT_NEAR(Dot(b.n, Normalize(x)), 1, 1e-12);
  ASSERT_TRUE(BoundaryFor(ctx, nullptr, nullptr, x, 0, &b));
  EXPECT_NEAR(b.distance, 1 - Length(x), 1e-12);
}

TEST(MsBoundary, OnAFlatFaceTheSourcePlaneIsTheFace) {
  const auto scene = SceneFromJson(R"({
    "description": "a medium box",
    "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov": 30, "resolution": [4, 4]},
    "media": [{"name": "milk", "sigma_t": 1, "albedo": 0.9, "g": 0}],
    "materials": [{"name": "matched", "type": "null"}],
    "shapes": [{"type": "box", "min": [-5, -5, -5], "max": [5, 0, 5], "material": "matched", "medium": "milk"}],
    "lights": [{"type": "directional", "direction": [0, -1, 0], "irradiance": 1}]
  })");
  const MsBoundaryContext ctx = MakeBoundaryContext(*scene, 0, MsBoundary::kImage, nullptr);
  EXPECT_FALSE(ctx.exact);
  const SourcePlane top{Vec3(-1, 0, 0.5), Vec3(0, 1, 0), 0};
  BoundaryPoint b;
  for (const Vec3& x : {Vec3(0.3, -0.7, -0.2), Vec3(2, -1.5, 1), Vec3(-1, -0.01, 0.5)}) {
    ASSERT_TRUE(BoundaryFor(ctx, &top, nullptr, x, 0, &b));
    EXPECT_NEAR(b.distance, -x.y, 1e-9) << x.x;
    EXPECT_NEAR(b.n.y, 1, 1e-9) << x.x;
  }
}

// The wide slab of configs/scenes/boundary_slab.json with albedo a, g and
// boundary material `material` ("matched" or "glass").
std::string Slab(double albedo, double g, const std::string& material) {
  std::ifstream in(std::string(HAZE_SOURCE_DIR) + "/configs/scenes/boundary_slab.json");
  nlohmann::json j = nlohmann::json::parse(in);
  j["media"][0]["albedo"] = albedo;
  j["media"][0]["g"] = g;
  j["shapes"][0]["material"] = material;
  // A 40 x 40 mfp view (still 30 mfp from the side faces): more of each
  // pass's light paths reach it than the scene's 2 x 2.
  j["camera"]["extent"] = 40;
  return j.dump();
}

// vrl_ms's ms layer per ms_boundary mode (default table grid, 2^18
// photons; the slab is gray, so channel 0 stands for all): the image mean
// over 8 seeds of 100 passes, its error from their spread (the pixels of a
// pass share its light paths, so the film's per-pixel errors would not do).
// path_traced: add vrl_ms's own orders >= 3 (order.3plus: light that reached
// the camera-side event from a surface, which the surface branch traces).
std::map<std::string, Estimate> MsLayers(const std::string& scene, const std::string& cache_dir,
                                         bool path_traced = false) {
  std::map<std::string, Estimate> out;
  constexpr int kSeeds = 8;
  for (const std::string mode : {"none", "image", "halfspace"}) {
    SampleMean mean;
    for (int s = 0; s < kSeeds; ++s) {
      const MsRendered r = RenderMs(
          scene, "vrl_ms", 100, {{"ms_boundary", mode}, {"vrl_paths", "1024"}, {"table_photons", "262144"}},
          31 + uint64_t(s), 3, cache_dir, TableGrid());
      EXPECT_EQ(r.film.discarded(), 0);
      mean.Add(ImageMean(r.film, r.film.layout().MsLayer(), 0).mean +
               (path_traced ? ImageMean(r.film, r.film.layout().OrderLayer(3), 0).mean : 0.0));
    }
    out[mode] = mean.Get();
  }
  return out;
}

// One cell of the index-matched wide slab: vrl_ms's ms layer per mode
// against volpath's orders >= 3. The headline case (albedo 0.99: `none`
// 3.2x) and both g at 0.9 are tests, one each so that ctest runs them side
// by side; all six cells of the issue are configs/experiments/ms-boundary.json
// (20 min).
void CheckIndexMatchedSlab(double albedo, double g, int volpath_passes) {
  TempDir dir;
  const std::string scene = Slab(albedo, g, "matched");
  // volpath's orders >= 3 (min_order 3: the color layer).
  const Rendered vp = Render(scene, "volpath", volpath_passes, {{"min_order", "3"}}, 5);
  const Estimate ref = ImageMean(vp.film, 0, 0);  // volpath's pixels are independent
  const auto ms = MsLayers(scene, dir.str());
  for (const auto& [mode, e] : ms)
    std::cout << "albedo " << albedo << ", g " << g << ", " << mode << ": ms " << e.mean << " +- " << e.se
              << ", volpath " << ref.mean << " +- " << ref.se << ", ratio " << e.mean / ref.mean << "\n";
  const double se = std::hypot(ms.at("halfspace").se, ref.se);
  EXPECT_LT(se, 0.01 * ref.mean) << "too noisy to be a test";
  EXPECT_NEAR(ms.at("halfspace").mean, ref.mean, 0.03 * ref.mean + 4 * se);
  // The image rule alone keeps its own error (a half-space tracer puts it
  // at +2.9 % at albedo 0.9, g = 0, -0.2 % at 0.7, +3.1 % at 0.99, g = 0).
  EXPECT_NEAR(ms.at("image").mean, ref.mean, 0.06 * ref.mean + 4 * std::hypot(ms.at("image").se, ref.se));
  // The unbounded lookup is measurably off (+54 % and +8 % at albedo 0.9,
  // 3.2x at 0.99).
  EXPECT_GT(ms.at("none").mean, ref.mean * 1.04 + 4 * std::hypot(ms.at("none").se, ref.se));
}

TEST(MsBoundary, MsLayerMatchesOrdersAboveTwoOnAnIndexMatchedWideSlabAlbedo09) {
  CheckIndexMatchedSlab(0.9, 0.0, 250000);
}

TEST(MsBoundary, MsLayerMatchesOrdersAboveTwoOnAnIndexMatchedWideSlabAlbedo09G07) {
  CheckIndexMatchedSlab(0.9, 0.7, 250000);
}

TEST(MsBoundary, MsLayerMatchesOrdersAboveTwoOnAnIndexMatchedWideSlabAlbedo099) {
  // Paths 10x longer than at 0.9, variance per pass no larger: fewer passes.
  CheckIndexMatchedSlab(0.99, 0.0, 50000);
}

// Behind IOR 1.5 (albedo 0.9, g 0) against vrl's orders >= 3 (volpath
// cannot see a directional light through glass). vrl_ms's orders >= 3 are
// its ms layer plus its order.3plus: light whose last interaction before
// the camera-side event is an internal reflection is path-traced by the
// surface branch, whose volume events reach the light by manifold NEE.
// That part is 12.5 % of orders >= 3 here (an independent half-space
// tracer, which agrees with vrl on the rest to 2 %); before MNEE both
// integrators missed it. halfspace measures -2.1 % of vrl, none -0.4 %,
// image -4.1 % (configs/experiments/ms-boundary-glass.json).
TEST(MsBoundary, HalfspaceMsLayerMatchesVrlBehindGlass) {
  TempDir dir;
  const std::string scene = Slab(0.9, 0.0, "glass");
  // vrl's orders >= 3 over 8 seeds (its pixels share light paths: the
  // error from the seeds' spread).
  SampleMean seeds;
  for (int s = 0; s < 8; ++s) {
    const Rendered vrl =
        Render(scene, "vrl", 1600, {{"min_order", "3"}, {"vrl_paths", "256"}}, 50 + uint64_t(s));
    seeds.Add(ImageMean(vrl.film, 0, 0).mean);
  }
  const Estimate ref = seeds.Get();
  const auto ms = MsLayers(scene, dir.str(), true);
  for (const auto& [mode, e] : ms)
    std::cout << "glass, albedo 0.9, g 0, " << mode << ": ms " << e.mean << " +- " << e.se << ", vrl "
              << ref.mean << " +- " << ref.se << ", ratio " << e.mean / ref.mean << "\n";
  const double se = std::hypot(ms.at("halfspace").se, ref.se);
  EXPECT_LT(se, 0.015 * ref.mean) << "too noisy to be a test";
  EXPECT_NEAR(ms.at("halfspace").mean, ref.mean, 0.05 * ref.mean + 4 * se);
  // The gain only adds light (reflection), on top of the image rule.
  EXPECT_GT(ms.at("halfspace").mean, ms.at("image").mean);
}

}  // namespace
}  // namespace haze::test
