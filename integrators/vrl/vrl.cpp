// vrl: virtual ray lights (Novak, Nowrouzezahrai, Dachsbacher, Jarosz 2012,
// "Virtual ray lights for rendering scenes with participating media"),
// unbiased (no clamping by default).
//
// Parameters (besides min_order / max_order):
//   vrl_paths  (int, 256)   light paths traced per pass; each of their
//                           segments inside a medium is a VRL
//   max_depth  (int, -1)    maximum scattering events (surface + volume) of
//                           each subpath, light and camera, separately; -1: none
//   rr_depth   (int, 3)     events before Russian roulette starts
//   clamp      (real, 0)    cap on the largest channel of each VRL
//                           contribution to a pixel (0: off; biased when on)
//   mnee       (bool, true) manifold next-event estimation of delta lights
//                           behind one refractive interface (common/mnee.h)
//
// Light pass: vrl_paths light paths per pass (Rng keyed by seed, pass and
// path index) through index-matched and dielectric boundaries (importance
// transport: no eta^2 at refraction). Each free flight inside a scattering
// medium becomes a VRL from its start over the sampled flight (to the next
// volume event or surface), with the throughput at its start and k, the
// volume events before it. Transmittance along a VRL is carried by its
// sampled length: a point v lies on it with probability p_pass(v) = mean over
// channels of Tr(v) (the spectral-MIS flight of media_sampling.h), so the
// gather weights v by Tr(v) / p_pass(v) (1 for gray media).
//
// Gather: camera paths as in volpath through null, mirror and dielectric
// boundaries (the camera prefix). A prefix segment [0, s) inside a medium is
// not sampled by free flights; it passes with transmittance Tr(s) and
// receives, split by the last interaction of the light before the camera
// ray's event at u:
//  - a volume event on a VRL (order k + 2): every VRL of the pass, one joint
//    sample each (eq. 10-12 of the paper: v by the sinh warp around the
//    closest approach of the two lines, then u by equiangular sampling about
//    the VRL point), HG phase at both points, Tr along the camera ray, the
//    VRL and the connection (ShadowTransmittance: index-matched boundaries
//    pass, other surfaces block). In anisotropic media u is drawn instead
//    from the product of both phase functions: along the camera line it
//    depends on the equiangular angle alone, so a 16-bin table of it in
//    that angle (mixed with 10 % uniform) replaces the uniform angle
//    (WeightedEquiangularSampler); v keeps the isotropic sinh warp.
//  - the light itself (order 1): next-event estimation at one point u drawn
//    from a one-sample MIS mixture of equiangular sampling about a point on
//    a chosen light and truncated exponential sampling. Where a dielectric
//    blocks the way to a point, spot or directional light, manifold NEE
//    (Hanika et al. 2015, one refractive vertex: integrators/common/mnee.h)
//    finds the refracted path instead;
//  - a surface: from the same u, an HG-sampled ray that may not scatter in
//    media before its next surface, then volpath from that surface (all
//    orders >= 1). Emitters hit by that ray are weighted against the NEE
//    by the power heuristic. This branch is also how single scattering
//    from area lights through a refractive boundary is rendered (light
//    behind glass reaches u only by refraction, never by NEE): unbiased, but
//    noisier than manifold NEE, which serves the delta lights that no
//    sampled direction can hit.
// At the first diffuse surface the camera path continues exactly as volpath
// (NEE, BSDF sampling, free flights, all orders), without VRL gathering: the
// light that media send onto surfaces is path traced.
// The uniforms of one VRL's estimate on a camera segment come from a Philox
// block keyed by one draw per segment and counted by the VRL's id (path,
// segment), so a VRL's estimate does not depend on which other VRLs exist:
// vrl_ms's order layers below m are bitwise vrl's (tests/physics/vrl_ms_test.cpp).
//
// vrl_ms (tables mode; PHYSICS.md "How integrators use them"; parameters
// ms_order = m, table_photons, table_tolerance, ms_samples): light paths
// stop once no later segment is needed (k > 0 and k + 2 >= m); VRLs with k
// events feed the VRL estimator only for orders k + 2 < m. Every k = 0 VRL
// is also the source of the segment table R_m over its chord (the
// attenuated ray from its start to the next surface, power = throughput at
// its start: the table has the attenuation built in), which adds orders >= m
// on camera-prefix segments in the same medium (vrl_ms_gather.h) to "color"
// and "ms". Order 1 and the surface branch are vrl's. The tables assume an
// unbounded medium; ms_boundary (integrators/common/ms_boundary.h) corrects
// each lookup for the nearest boundary (default halfspace). VRLs in other
// media are left out of the table part (PHYSICS.md, "Where tables are
// wrong").
#include "integrators/vrl/vrl.h"

#include <array>
#include <stdexcept>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "engine/core/frame.h"
#include "integrators/common/media_sampling.h"
#include "integrators/common/mnee.h"
#include "integrators/common/path_params.h"
#include "integrators/vrl/vrl_sampling.h"
#include "mstables/table_set.h"

namespace haze {

namespace {
constexpr int64_t kPathsPerChunk = 16;
constexpr uint64_t kLightStreamBit = uint64_t(1) << 62;  // apart from pixel streams
constexpr int kMaxLocalOrders = 64;                      // per-order sums kept on the stack

// Transmittance along a VRL over its probability of reaching v.
inline RGB VrlLengthWeight(const Medium& m, double v) {
  if (m.sigma_t.IsGray()) return RGB(1.0);
  const RGB tr = m.Transmittance(v);
  const double p = tr.Average();
  return p > 0 ? tr / p : RGB(0);
}

// A pinhole camera may sit inside shapes; parallel projections start outside.
MediumStack CameraStack(const Scene& scene) {
  return scene.camera.type == Camera::Type::kPerspective ? MediumStackAt(scene, scene.camera.eye)
                                                         : MediumStack(scene.camera_medium);
}

bool HasDielectric(const Scene& scene) {
  for (const Material& m : scene.materials)
    if (m.type == MaterialType::kDielectric) return true;
  return false;
}

// Two uniforms for (VRL id, use tag, sample) from a camera segment's key.
inline std::array<double, 2> KeyedUniforms(uint64_t key, uint64_t id, uint32_t tag, uint32_t sample) {
  const auto b =
      Philox4x32({uint32_t(id), uint32_t(id >> 32), tag, sample}, {uint32_t(key), uint32_t(key >> 32)});
  return {double(((uint64_t(b[0]) << 32) | b[1]) >> 11) * 0x1.0p-53,
          double(((uint64_t(b[2]) << 32) | b[3]) >> 11) * 0x1.0p-53};
}
}  // namespace

std::vector<ParamSpec> VrlIntegrator::Params() {
  using T = ParamSpec::Type;
  std::vector<ParamSpec> params = PathLengthParams();
  params[0].doc = "maximum scattering events (surface + volume) of each subpath (-1: unlimited)";
  params.insert(
      params.begin(),
      {"vrl_paths", T::kInt, "256", 1, 1e7, {}, "light paths per pass (their medium segments are VRLs)"});
  params.push_back(
      {"clamp", T::kReal, "0", 0, 1e30, {}, "cap per VRL contribution, largest channel (0: off; biased)"});
  params.push_back(
      {"mnee", T::kBool, "true", 0, 1, {}, "manifold NEE of delta lights behind a refractive interface"});
  return params;
}

std::vector<ParamSpec> VrlIntegrator::MsParams() {
  std::vector<ParamSpec> params = Params();
  params.push_back({"ms_samples",
                    ParamSpec::Type::kInt,
                    "1",
                    1,
                    64,
                    {},
                    "table-part samples per camera segment and k = 0 VRL"});
  return params;
}

VrlIntegrator::VrlIntegrator(const Scene& scene, const RenderSettings& settings,
                             const IntegratorParams& params, bool tables)
    : Integrator(scene, settings),
      max_depth_(params.Int("max_depth")),
      rr_depth_(params.Int("rr_depth")),
      vrl_paths_(params.Int("vrl_paths")),
      clamp_(params.Real("clamp")),
      mnee_(params.Bool("mnee") && HasDielectric(scene)),
      camera_stack_(CameraStack(scene)),
      scene_center_((scene.bounds.lo + scene.bounds.hi) * 0.5),
      scene_radius_(scene.BoundingRadius()) {
  for (const Light& light : scene.lights) {
    const bool positional = light.type == LightType::kPoint || light.type == LightType::kSpot;
    light_stacks_.push_back(positional ? MediumStackAt(scene, light.position)
                                       : MediumStack(scene.camera_medium));
  }
  if (!tables) return;
  tables_ = true;
  ms_order_ = params.Int("ms_order");
  ms_samples_ = params.Int("ms_samples");
  ms_on_ = TablePartOn(settings, ms_order_, "vrl_ms");
  ms_tables_ =
      CollectSegmentTables(scene, *settings.tables, ms_order_, ParseMsBoundary(params.Choice("ms_boundary")));
}

std::unique_ptr<PassState> VrlIntegrator::CreatePassState() const {
  auto state = std::make_unique<VrlPassState>();
  state->chunks.resize(size_t((vrl_paths_ + kPathsPerChunk - 1) / kPathsPerChunk));
  return state;
}

void VrlIntegrator::LightPass(int64_t pass, PassState* state) const {
  auto& s = *static_cast<VrlPassState*>(state);
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, s.chunks.size(), 1),
      [&](const tbb::blocked_range<size_t>& r) {
        for (size_t c = r.begin(); c != r.end(); ++c) {
          s.chunks[c].clear();  // keeps its capacity
          const int64_t end = std::min<int64_t>(vrl_paths_, int64_t(c + 1) * kPathsPerChunk);
          for (int64_t path = int64_t(c) * kPathsPerChunk; path < end; ++path)
            TraceLightPath(pass, uint64_t(path), s.chunks[c]);
        }
      },
      tbb::simple_partitioner());
  s.vrls.clear();
  for (const auto& chunk : s.chunks) s.vrls.insert(s.vrls.end(), chunk.begin(), chunk.end());
}

void VrlIntegrator::TraceLightPath(int64_t pass, uint64_t path, std::vector<Vrl>& out) const {
  if (scene_.lights.empty()) return;
  Rng rng(settings_.seed, uint64_t(pass), kLightStreamBit | path);
  const size_t light_index = rng.UniformInt(uint32_t(scene_.lights.size()));
  const Light& light = scene_.lights[light_index];
  LightEmission em;
  const Point2 u_pos{rng.Uniform(), rng.Uniform()}, u_dir{rng.Uniform(), rng.Uniform()};
  if (!SampleLightEmission(light, scene_.shapes, scene_center_, scene_radius_, u_pos, u_dir, &em)) return;

  MediumStack stack = light_stacks_[light_index];
  Vec3 origin = em.p;
  if (light.type == LightType::kArea) {
    origin = OffsetRayOrigin(em.p, em.n, em.d);
    stack = MediumStackAt(scene_, origin);
  }
  // The gather averages over the pass's light paths.
  RGB beta = em.beta * (double(scene_.lights.size()) / double(vrl_paths_));
  const double beta_start = beta.MaxComponent();
  Ray ray{origin, em.d, kInf};
  int order = 0, depth = 0;
  uint32_t segment = 0;
  Vec3 entry_n;  // of the surface the current ray leaves (Vrl::entry_n)
  int entry_shape = -1;

  // A VRL with k events gives order k + 2.
  while (!OrderBeyondRange(order + 2) && NeedsSegments(order)) {
    SurfaceHit hit;
    const bool found = scene_.Intersect(ray, &hit);
    const int medium_index = stack.Current();
    if (medium_index >= 0) {
      const Medium& medium = scene_.media[size_t(medium_index)];
      const double chord = found ? hit.t : kInf;
      const FreeFlight flight = SampleFreeFlight(medium, chord, rng);
      // A zero-extinction channel can send the flight to infinity: no VRL then.
      if (!medium.sigma_s.IsBlack() && std::isfinite(flight.t) && flight.t > 0)
        out.push_back({ray.o, ray.d, flight.t, beta, medium_index, order, chord, (path << 32) | segment++,
                       entry_n, entry_shape});
      beta *= flight.weight;
      if (beta.IsBlack()) break;
      if (flight.scattered) {
        ++order;
        ++depth;
        if (max_depth_ >= 0 && depth > max_depth_) break;
        const Vec3 p = ray.At(flight.t);
        ray = Ray{p, SampleHenyeyGreenstein(ray.d, medium.g, {rng.Uniform(), rng.Uniform()}), kInf};
        entry_shape = -1;
        if (depth >= rr_depth_ && !SurviveRussianRoulette(beta.MaxComponent() / beta_start, rng, beta)) break;
        continue;
      }
    }
    if (!found) break;

    const Material& material = scene_.MaterialAt(hit);
    if (material.type == MaterialType::kNull) {
      stack.Cross(scene_, hit.shape, hit.n, ray.d);
      ray = Ray{hit.p + ray.d * SurfaceEpsilon(hit.p), ray.d, kInf};
      entry_n = Dot(hit.n, ray.d) < 0 ? hit.n : -hit.n;
      entry_shape = hit.shape;
      continue;
    }
    ++depth;
    if (max_depth_ >= 0 && depth > max_depth_) break;
    const double u_lobe = rng.Uniform();
    const auto bs = SampleBsdf(material, -ray.d, hit.n, u_lobe, {rng.Uniform(), rng.Uniform()},
                               TransportMode::kImportance);
    if (!bs) break;
    beta *= bs->weight;
    if (beta.IsBlack()) break;
    if (bs->transmitted) stack.Cross(scene_, hit.shape, hit.n, bs->wi);
    ray = Ray{OffsetRayOrigin(hit.p, hit.n, bs->wi), bs->wi, kInf};
    entry_n = Dot(hit.n, ray.d) < 0 ? hit.n : -hit.n;
    entry_shape = hit.shape;
    if (depth >= rr_depth_ && !SurviveRussianRoulette(beta.MaxComponent() / beta_start, rng, beta)) break;
  }
}

void VrlIntegrator::RenderTile(const Tile& tile, int64_t pass, const PassState* state,
                               PassImage& image) const {
  const std::vector<Vrl>& vrls = static_cast<const VrlPassState*>(state)->vrls;
  const int width = settings_.layout.width();
  for (int y = tile.y0; y < tile.y1; ++y) {
    for (int x = tile.x0; x < tile.x1; ++x) {
      const int pixel = y * width + x;
      Rng rng(settings_.seed, uint64_t(pass), uint64_t(pixel));
      const double jx = rng.Uniform(), jy = rng.Uniform();
      Walk w;
      w.ray = scene_.camera.GenerateRay(x + jx, y + jy);
      w.stack = camera_stack_;
      w.last_vertex = w.ray.o;
      TraceWalk(w, pixel, rng, vrls, image);
    }
  }
}

void VrlIntegrator::Add(PassImage& image, int pixel, int order, RGB value) const {
  if (OrderInRange(order) && !value.IsBlack()) image.AddContribution(pixel, order, value);
}

RGB VrlIntegrator::EstimateDirect(const Vec3& p, const Vec3& n, const Vec3& wo, const Material* material,
                                  double g, const MediumStack& stack, int light_index, Point2 u) const {
  const Light& light = scene_.lights[size_t(light_index)];
  LightSample ls;
  if (!SampleLight(light, scene_.shapes, p, u, &ls)) return RGB(0);
  RGB f;
  double scatter_pdf;
  Vec3 origin = p;
  if (material) {
    f = EvalBsdf(*material, wo, ls.wi, n) * std::abs(Dot(ls.wi, n));
    scatter_pdf = PdfBsdf(*material, wo, ls.wi, n);
    origin = OffsetRayOrigin(p, n, ls.wi);
  } else {
    const double phase = HenyeyGreenstein(Dot(-ls.wi, wo), g);  // light travels along -wi, then along wo
    f = RGB(phase);
    scatter_pdf = phase;
  }
  if (f.IsBlack()) return RGB(0);
  const Ray shadow =
      ls.delta ? Ray{origin, ls.wi, ls.distance} : ShadowRayBetween(p, material ? n : Vec3(), ls.p, ls.n);
  const RGB tr = ShadowTransmittance(scene_, shadow.o, shadow.d, shadow.tmax, stack);
  if (tr.IsBlack()) {
    // Behind a refractive interface a delta light arrives only refracted.
    if (!ls.delta || material || !mnee_) return RGB(0);
    ManifoldLightSample ms;
    if (!SampleManifoldLight(scene_, light, p, stack, &ms)) return RGB(0);
    return ms.weight * (HenyeyGreenstein(Dot(-ms.wi, wo), g) * double(scene_.lights.size()));
  }
  const double light_pdf = ls.pdf / double(scene_.lights.size());
  const double mis = ls.delta ? 1.0 : PowerHeuristic(light_pdf, scatter_pdf);
  return f * tr * ls.radiance * (mis / light_pdf);
}

RGB VrlIntegrator::VrlContribution(const Vrl& vrl, const Vec3& o, const Vec3& d, double tmax,
                                   const Medium& mc, const MediumStack& stack, double u1, double u2) const {
  const Medium& ml = scene_.media[size_t(vrl.medium)];
  const VrlPointSampler vs(o, d, vrl.o, vrl.d, vrl.length);
  const double v = vs.Sample(u1);
  const double pdf_v = vs.Pdf(v);
  const Vec3 xl = vrl.o + vrl.d * v;
  const EquiangularSampler es(o, d, 0, tmax, xl);
  if (!es.valid()) return RGB(0);
  double t, pdf_t;
  if (ml.g == 0 && mc.g == 0) {
    t = es.Sample(u2);
    pdf_t = es.Pdf(t);
  } else {
    // Along the camera line the light travels from xl toward n cos + d sin
    // (theta the equiangular angle, n the unit vector from xl to its foot),
    // so both phase functions depend on theta alone: sample their product.
    Vec3 n = o + d * es.foot() - xl;
    const double n_length = Length(n);
    n = n_length > 0 ? n / n_length : Frame(d).s;
    const double along_n = Dot(vrl.d, n), along_d = Dot(vrl.d, d);
    const WeightedEquiangularSampler ws(es, [&](double sin_t, double cos_t) {
      return HenyeyGreenstein(along_n * cos_t + along_d * sin_t, ml.g) * HenyeyGreenstein(-sin_t, mc.g);
    });
    t = ws.Sample(u2);
    pdf_t = ws.Pdf(t);
  }
  if (!(pdf_v > 0 && pdf_t > 0) || !std::isfinite(t)) return RGB(0);
  const Vec3 xc = o + d * t;
  const Vec3 e = xl - xc;
  const double dist2 = LengthSquared(e);
  if (!(dist2 > 0)) return RGB(0);
  const double dist = std::sqrt(dist2);
  const Vec3 w = e / dist;  // from the camera-ray point toward the VRL point
  // Eq. 3 of the paper: sigma_s p Tr at both ends, 1/d^2 and Tr between them.
  const double f =
      HenyeyGreenstein(Dot(vrl.d, -w), ml.g) * HenyeyGreenstein(Dot(w, d), mc.g) / (dist2 * pdf_v * pdf_t);
  const RGB value = mc.sigma_s * mc.Transmittance(t) * ml.sigma_s * VrlLengthWeight(ml, v) * vrl.power * f;
  if (value.IsBlack() || !value.IsFinite()) return RGB(0);
  const RGB tr = ShadowTransmittance(scene_, xc, w, dist, stack);
  return value * tr;
}

void VrlIntegrator::GatherSegment(const Walk& w, double tmax, int pixel, Rng& rng,
                                  const std::vector<Vrl>& vrls, PassImage& image) const {
  const Medium& m = scene_.media[size_t(w.stack.Current())];
  if (m.sigma_s.IsBlack()) return;
  const Vec3 o = w.ray.o, d = w.ray.d;

  // Direct light and light from surfaces, at one sampled point u.
  const auto& lights = scene_.lights;
  if (!lights.empty() && !OrderBeyondRange(1) && (max_depth_ < 0 || w.depth + 1 <= max_depth_)) {
    const int light_index = int(rng.UniformInt(uint32_t(lights.size())));
    const Light& light = lights[size_t(light_index)];
    const Point2 ul{rng.Uniform(), rng.Uniform()};
    Vec3 center = light.position;  // point and spot lights
    bool has_center = light.type != LightType::kDirectional;
    if (light.type == LightType::kArea) {
      Vec3 n;  // the same point SampleLight picks from ul (uniform by area)
      SampleShapeArea(scene_.shapes[size_t(light.shape)], light.triangle_cdf, ul, &center, &n);
    }
    const EquiangularSampler eq(o, d, 0, tmax, center);
    const TruncatedExpSampler ex(m.sigma_t.Average(), tmax);
    const bool use_eq = has_center && eq.valid(), use_ex = ex.valid();
    if (use_eq || use_ex) {
      const double pick = rng.Uniform(), ut = rng.Uniform();
      const bool by_eq = use_eq && (!use_ex || pick < 0.5);
      const double t = by_eq ? eq.Sample(ut) : ex.Sample(ut);
      const double pdf = use_eq && use_ex ? 0.5 * (eq.Pdf(t) + ex.Pdf(t)) : (use_eq ? eq.Pdf(t) : ex.Pdf(t));
      const RGB beta = pdf > 0 && std::isfinite(t) ? w.beta * m.Transmittance(t) * m.sigma_s / pdf : RGB(0);
      if (!beta.IsBlack()) {
        const Vec3 p = o + d * t;
        if (OrderInRange(1))
          Add(image, pixel, 1, beta * EstimateDirect(p, Vec3(), -d, nullptr, m.g, w.stack, light_index, ul));
        Walk b;
        b.ray = Ray{p, SampleHenyeyGreenstein(d, m.g, {rng.Uniform(), rng.Uniform()}), kInf};
        b.stack = w.stack;
        b.beta = beta;
        b.eta_scale = w.eta_scale;
        b.order = 1;
        b.depth = w.depth + 1;
        b.specular = false;
        b.scatter_pdf = HenyeyGreenstein(Dot(d, b.ray.d), m.g);
        b.last_vertex = p;
        b.mode = Mode::kNoScatter;
        if (b.depth < rr_depth_ || SurviveRussianRoulette((b.beta * b.eta_scale).MaxComponent(), rng, b.beta))
          TraceWalk(b, pixel, rng, vrls, image);
      }
    }
  }

  // Light whose last event was on a VRL; the table part from k = 0 VRLs.
  const uint64_t key = rng.NextU64();
  if (vrls.empty()) return;
  const int medium_index = w.stack.Current();
  const MsMediumTables* ms =
      ms_on_ && ms_tables_[size_t(medium_index)].any() ? &ms_tables_[size_t(medium_index)] : nullptr;
  RGB ms_sum;
  SegmentBoundaries boundaries;  // prepared at the first table sample that needs it (meshes only)
  bool boundaries_ready = false;
  const int buckets = settings_.layout.order_buckets();
  const int local = std::min(buckets, kMaxLocalOrders - 1);
  RGB sums[kMaxLocalOrders];
  int lo = kMaxLocalOrders, hi = -1;
  for (const Vrl& vrl : vrls) {
    if (ms && vrl.prior_events == 0 && vrl.medium == medium_index) {
      if (!boundaries_ready) {  // every lookup needs x's boundary, sources on a surface too
        PrepareSegmentBoundaries(ms->boundary, o, d, tmax, &boundaries);
        boundaries_ready = true;
      }
      for (int i = 0; i < ms_samples_; ++i) {
        const auto u = KeyedUniforms(key, vrl.id, 1, uint32_t(i));
        const double u_pick = (i + u[0]) / ms_samples_;  // stratified over the strategies
        const double u_far =
            ms->boundary.mode == MsBoundary::kNone ? 0.0 : KeyedUniforms(key, vrl.id, 2, uint32_t(i))[0];
        const SourcePlane plane{vrl.o, vrl.entry_n, vrl.entry_shape};
        ms_sum += EstimateMsSegment(*ms, vrl.o, vrl.d, vrl.chord, vrl.power, o, d, tmax, u_pick, u[1], u_far,
                                    &boundaries, vrl.entry_shape >= 0 ? &plane : nullptr);
      }
    }
    const int order = vrl.prior_events + 2;
    if (!OrderInRange(order) || (tables_ && order >= ms_order_)) continue;
    const auto u = KeyedUniforms(key, vrl.id, 0, 0);
    RGB c = w.beta * VrlContribution(vrl, o, d, tmax, m, w.stack, u[0], u[1]);
    if (c.IsBlack()) continue;
    if (clamp_ > 0) {
      const double mx = c.MaxComponent();
      if (mx > clamp_) c *= clamp_ / mx;
    }
    if (order < local || (order >= buckets && buckets == local)) {
      const int k = std::min(order, local);
      sums[k] += c;
      lo = std::min(lo, k);
      hi = std::max(hi, k);
    } else {
      Add(image, pixel, order, c);
    }
  }
  for (int k = lo; k <= hi; ++k)
    if (!sums[k].IsBlack()) image.AddContribution(pixel, k, sums[k]);  // orders checked above
  if (!ms_sum.IsBlack()) image.AddTableContribution(pixel, w.beta * ms_sum / double(ms_samples_));
}

void VrlIntegrator::TraceWalk(Walk w, int pixel, Rng& rng, const std::vector<Vrl>& vrls,
                              PassImage& image) const {
  const bool has_lights = !scene_.lights.empty();
  while (true) {
    SurfaceHit hit;
    const bool found = scene_.Intersect(w.ray, &hit);
    const double tmax = found ? hit.t : kInf;

    const int medium_index = w.stack.Current();
    if (medium_index >= 0) {
      const Medium& medium = scene_.media[size_t(medium_index)];
      if (w.mode == Mode::kFree) {
        const FreeFlight flight = SampleFreeFlight(medium, tmax, rng);
        w.beta *= flight.weight;
        if (w.beta.IsBlack()) break;
        if (flight.scattered) {
          ++w.order;
          ++w.depth;
          if (OrderBeyondRange(w.order) || (max_depth_ >= 0 && w.depth > max_depth_)) break;
          const Vec3 p = w.ray.At(flight.t);
          if (has_lights && OrderInRange(w.order)) {
            const int li = int(rng.UniformInt(uint32_t(scene_.lights.size())));
            const Point2 u{rng.Uniform(), rng.Uniform()};
            Add(image, pixel, w.order,
                w.beta * EstimateDirect(p, Vec3(), -w.ray.d, nullptr, medium.g, w.stack, li, u));
          }
          const Vec3 wi = SampleHenyeyGreenstein(w.ray.d, medium.g, {rng.Uniform(), rng.Uniform()});
          w.specular = false;
          w.scatter_pdf = HenyeyGreenstein(Dot(w.ray.d, wi), medium.g);
          w.last_vertex = p;
          w.ray = Ray{p, wi, kInf};
          if (w.depth >= rr_depth_ &&
              !SurviveRussianRoulette((w.beta * w.eta_scale).MaxComponent(), rng, w.beta))
            break;
          continue;
        }
      } else {
        // Gathered (or event-free) segment: it passes with its transmittance.
        if (w.mode == Mode::kGather) GatherSegment(w, tmax, pixel, rng, vrls, image);
        w.beta *= medium.Transmittance(tmax);
        if (w.beta.IsBlack()) break;
      }
    }
    if (!found) break;

    const Shape& shape = scene_.shapes[size_t(hit.shape)];
    const Material& material = scene_.materials[size_t(shape.material)];
    if (!shape.emission.IsBlack()) {
      const RGB le = AreaLightEmitted(shape, hit.n, -w.ray.d);
      if (!le.IsBlack()) {
        double mis = 1.0;
        if (!w.specular) {
          const Light& light = scene_.lights[size_t(scene_.shape_light[size_t(hit.shape)])];
          const double light_pdf =
              AreaLightPdf(light, w.last_vertex, hit.p, hit.n) / double(scene_.lights.size());
          mis = PowerHeuristic(w.scatter_pdf, light_pdf);
        }
        Add(image, pixel, w.order, w.beta * le * mis);
      }
    }

    if (material.type == MaterialType::kNull) {
      w.stack.Cross(scene_, hit.shape, hit.n, w.ray.d);
      w.ray = Ray{hit.p + w.ray.d * SurfaceEpsilon(hit.p), w.ray.d, kInf};
      continue;
    }

    ++w.depth;
    if (max_depth_ >= 0 && w.depth > max_depth_) break;
    const bool specular_material = IsSpecular(material);
    if (w.mode == Mode::kNoScatter || (w.mode == Mode::kGather && !specular_material)) w.mode = Mode::kFree;
    const Vec3 wo = -w.ray.d;
    if (has_lights && !specular_material) {
      const int li = int(rng.UniformInt(uint32_t(scene_.lights.size())));
      const Point2 u{rng.Uniform(), rng.Uniform()};
      Add(image, pixel, w.order, w.beta * EstimateDirect(hit.p, hit.n, wo, &material, 0, w.stack, li, u));
    }
    const double u_lobe = rng.Uniform();
    const Point2 u{rng.Uniform(), rng.Uniform()};
    const auto bs = SampleBsdf(material, wo, hit.n, u_lobe, u, TransportMode::kRadiance);
    if (!bs) break;
    w.beta *= bs->weight;
    if (bs->transmitted) {
      w.stack.Cross(scene_, hit.shape, hit.n, bs->wi);
      if (material.type == MaterialType::kDielectric) {
        const double eta = Dot(wo, hit.n) > 0 ? material.ior : 1.0 / material.ior;
        w.eta_scale *= eta * eta;
      }
    }
    w.specular = bs->specular;
    w.scatter_pdf = bs->pdf;
    w.last_vertex = hit.p;
    w.ray = Ray{OffsetRayOrigin(hit.p, hit.n, bs->wi), bs->wi, kInf};
    if (w.beta.IsBlack()) break;
    if (w.depth >= rr_depth_ && !SurviveRussianRoulette((w.beta * w.eta_scale).MaxComponent(), rng, w.beta))
      break;
  }
}

}  // namespace haze
