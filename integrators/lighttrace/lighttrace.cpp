#include "integrators/lighttrace/lighttrace.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "integrators/common/media_sampling.h"
#include "integrators/common/path_params.h"

namespace haze {

namespace {

// Light paths per chunk: the unit of parallel work and of splat ordering.
constexpr int64_t kPathsPerChunk = 256;
// Light-path streams use their own index range, apart from pixel streams.
constexpr uint64_t kLightStreamBit = uint64_t(1) << 62;

struct LightTraceState final : PassState {
  std::vector<std::vector<LightTraceIntegrator::Splat>> chunks;
};

}  // namespace

std::vector<ParamSpec> LightTraceIntegrator::Params() {
  using T = ParamSpec::Type;
  std::vector<ParamSpec> params = PathLengthParams();
  params.push_back({"paths", T::kInt, "-1", -1, 1e9, {}, "light paths per pass (-1: one per pixel)"});
  return params;
}

LightTraceIntegrator::LightTraceIntegrator(const Scene& scene, const RenderSettings& settings,
                                           const IntegratorParams& params)
    : Integrator(scene, settings),
      max_depth_(params.Int("max_depth")),
      rr_depth_(params.Int("rr_depth")),
      paths_per_pass_(params.Int("paths") > 0 ? int64_t(params.Int("paths")) : settings.layout.num_pixels()),
      meter_(scene.camera.type == Camera::Type::kFluxMeter),
      scene_center_((scene.bounds.lo + scene.bounds.hi) * 0.5),
      scene_radius_(scene.BoundingRadius()) {
  // Point and spot lights may sit inside media; directional lights shoot from
  // outside the scene bounds; area lights are located per path.
  for (const Light& light : scene.lights) {
    const bool positional = light.type == LightType::kPoint || light.type == LightType::kSpot;
    light_stacks_.push_back(positional ? MediumStackAt(scene, light.position)
                                       : MediumStack(scene.camera_medium));
  }
}

std::unique_ptr<PassState> LightTraceIntegrator::CreatePassState() const {
  auto state = std::make_unique<LightTraceState>();
  state->chunks.resize(size_t((paths_per_pass_ + kPathsPerChunk - 1) / kPathsPerChunk));
  return state;
}

void LightTraceIntegrator::LightPass(int64_t pass, PassState* state) const {
  auto& chunks = static_cast<LightTraceState*>(state)->chunks;
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, chunks.size(), 1),
      [&](const tbb::blocked_range<size_t>& r) {
        for (size_t c = r.begin(); c != r.end(); ++c) {
          chunks[c].clear();  // keeps its capacity: no allocation once warm
          const int64_t end = std::min(paths_per_pass_, int64_t(c + 1) * kPathsPerChunk);
          for (int64_t path = int64_t(c) * kPathsPerChunk; path < end; ++path)
            TracePath(pass, uint64_t(path), chunks[c]);
        }
      },
      tbb::simple_partitioner());
}

void LightTraceIntegrator::FinishPass(int64_t, PassState* state, PassImage& image) const {
  for (const auto& chunk : static_cast<LightTraceState*>(state)->chunks)
    for (const Splat& s : chunk) image.AddContribution(s.pixel, s.order, s.value);
}

void LightTraceIntegrator::TracePath(int64_t pass, uint64_t path, std::vector<Splat>& splats) const {
  if (scene_.lights.empty()) return;
  Rng rng(settings_.seed, uint64_t(pass), kLightStreamBit | path);
  const size_t light_index = rng.UniformInt(uint32_t(scene_.lights.size()));
  const Light& light = scene_.lights[light_index];
  LightEmission em;
  const Point2 u_pos{rng.Uniform(), rng.Uniform()}, u_dir{rng.Uniform(), rng.Uniform()};
  if (!SampleLightEmission(light, scene_.shapes, scene_center_, scene_radius_, u_pos, u_dir, &em)) return;
  // Each pass estimates every pixel from paths_per_pass_ light paths.
  const double path_scale = double(scene_.lights.size()) / double(paths_per_pass_);
  const Camera& camera = scene_.camera;

  int order = 0, depth = 0;
  auto splat = [&](const Vec3& origin, const Camera::Connection& c, const RGB& value,
                   const MediumStack& stack) {
    if (!OrderInRange(order) || value.IsBlack()) return;  // callers leave flux meters out
    const RGB tr = ShadowTransmittance(scene_, origin, c.wi, c.distance, stack);
    if (tr.IsBlack()) return;
    const RGB v = value * tr * c.importance;
    splats.push_back({c.pixel, order, v});  // non-finite ones are counted when added
  };

  MediumStack stack = light_stacks_[light_index];
  Vec3 origin = em.p;
  if (light.type == LightType::kArea) {
    origin = OffsetRayOrigin(em.p, em.n, em.d);
    stack = MediumStackAt(scene_, origin);
    // The emitter itself as the camera sees it (s = 1, t = 1).
    Camera::Connection c;
    const Vec3 cam_origin = OffsetRayOrigin(em.p, em.n, em.n);
    if (!meter_ && camera.Connect(em.p, &c) && Dot(c.wi, em.n) > 0) {
      const RGB le = scene_.shapes[size_t(light.shape)].emission;
      splat(cam_origin, c, le * (Dot(c.wi, em.n) * path_scale / em.pdf_pos),
            MediumStackAt(scene_, cam_origin));
    }
  }
  RGB beta = em.beta * path_scale;
  const double beta_start = beta.MaxComponent();  // roulette on the throughput relative to emission
  Ray ray{origin, em.d, kInf};
  // Flux meter: the particle's power where its path crosses the meter (its
  // weight there, beta Tr / P(reaching it), in a medium).
  auto meter_crossing = [&](double t_end, const Medium* medium) {
    const Camera::MeterCrossing crossing = camera.CrossMeter(ray.o, ray.d, t_end);
    if (crossing.pixel < 0 || !OrderInRange(order)) return;
    RGB power = beta;
    if (medium) {
      const RGB tr = medium->Transmittance(crossing.t);
      power *= tr / FreeFlightDensity(*medium, tr, false);
    }
    splats.push_back({crossing.pixel, order, power * camera.MeterImportance()});
  };

  while (true) {
    SurfaceHit hit;
    const bool found = scene_.Intersect(ray, &hit);
    const int medium_index = stack.Current();
    if (medium_index < 0 && meter_) meter_crossing(found ? hit.t : kInf, nullptr);
    if (medium_index >= 0) {
      const Medium& medium = scene_.media[size_t(medium_index)];
      const FreeFlight flight = SampleFreeFlight(medium, found ? hit.t : kInf, rng);
      if (meter_) meter_crossing(flight.t, &medium);
      beta *= flight.weight;
      if (beta.IsBlack()) break;
      if (flight.scattered) {
        ++order;
        ++depth;
        if (OrderBeyondRange(order) || (max_depth_ >= 0 && depth > max_depth_)) break;
        const Vec3 p = ray.At(flight.t);
        Camera::Connection c;
        if (!meter_ && OrderInRange(order) && camera.Connect(p, &c))
          splat(p, c, beta * HenyeyGreenstein(Dot(ray.d, c.wi), medium.g), stack);
        ray = Ray{p, SampleHenyeyGreenstein(ray.d, medium.g, {rng.Uniform(), rng.Uniform()}), kInf};
        if (depth >= rr_depth_ && !SurviveRussianRoulette(beta.MaxComponent() / beta_start, rng, beta)) break;
        continue;
      }
    }
    if (!found) break;

    const Shape& shape = scene_.shapes[size_t(hit.shape)];
    const Material& material = scene_.materials[size_t(shape.material)];
    if (material.type == MaterialType::kNull) {
      stack.Cross(scene_, hit.shape, hit.n, ray.d);
      ray = Ray{hit.p + ray.d * SurfaceEpsilon(hit.p), ray.d, kInf};
      continue;
    }
    ++depth;
    if (max_depth_ >= 0 && depth > max_depth_) break;
    const Vec3 wo = -ray.d;
    if (!meter_ && !IsSpecular(material)) {
      Camera::Connection c;
      if (camera.Connect(hit.p, &c)) {
        const RGB f = EvalBsdf(material, wo, c.wi, hit.n) * std::abs(Dot(c.wi, hit.n));
        splat(OffsetRayOrigin(hit.p, hit.n, c.wi), c, beta * f, stack);
      }
    }
    const double u_lobe = rng.Uniform();
    const auto bs =
        SampleBsdf(material, wo, hit.n, u_lobe, {rng.Uniform(), rng.Uniform()}, TransportMode::kImportance);
    if (!bs) break;
    beta *= bs->weight;
    if (beta.IsBlack()) break;
    if (bs->transmitted) stack.Cross(scene_, hit.shape, hit.n, bs->wi);
    ray = Ray{OffsetRayOrigin(hit.p, hit.n, bs->wi), bs->wi, kInf};
    if (depth >= rr_depth_ && !SurviveRussianRoulette(beta.MaxComponent() / beta_start, rng, beta)) break;
  }
}

}  // namespace haze
