#include "integrators/volpath/volpath.h"

#include "integrators/common/media_sampling.h"
#include "integrators/common/path_params.h"

namespace haze {

std::vector<ParamSpec> VolPathIntegrator::Params() {
  using T = ParamSpec::Type;
  std::vector<ParamSpec> params = PathLengthParams();
  params.push_back(
      {"nee", T::kBool, "true", 0, 1, {}, "next-event estimation (false: emission by sampling alone)"});
  return params;
}

VolPathIntegrator::VolPathIntegrator(const Scene& scene, const RenderSettings& settings,
                                     const IntegratorParams& params)
    : Integrator(scene, settings),
      max_depth_(params.Int("max_depth")),
      rr_depth_(params.Int("rr_depth")),
      nee_(params.Bool("nee")) {}

void VolPathIntegrator::RenderTile(const Tile& tile, int64_t pass, const PassState*, PassImage& image) const {
  const int width = settings_.layout.width();
  for (int y = tile.y0; y < tile.y1; ++y) {
    for (int x = tile.x0; x < tile.x1; ++x) {
      const int pixel = y * width + x;
      Rng rng(settings_.seed, uint64_t(pass), uint64_t(pixel));
      const double jx = rng.Uniform(), jy = rng.Uniform();
      TracePath(pixel, x + jx, y + jy, rng, image);
    }
  }
}

RGB VolPathIntegrator::EstimateDirect(const Vec3& p, const Vec3& n, const Vec3& wo, const Material* material,
                                      double g, const MediumStack& stack, Rng& rng) const {
  const auto& lights = scene_.lights;
  const double select_pdf = 1.0 / double(lights.size());
  const Light& light = lights[rng.UniformInt(uint32_t(lights.size()))];
  const Point2 u{rng.Uniform(), rng.Uniform()};
  LightSample ls;
  if (!SampleLight(light, scene_.shapes, p, u, &ls)) return RGB(0);

  // Scattering toward the camera-side direction wo of light arriving along -wi.
  RGB f;
  double scatter_pdf;
  Vec3 origin = p;
  if (material) {
    f = EvalBsdf(*material, wo, ls.wi, n) * std::abs(Dot(ls.wi, n));
    scatter_pdf = PdfBsdf(*material, wo, ls.wi, n);
    origin = OffsetRayOrigin(p, n, ls.wi);
  } else {
    // Light travels along -wi, then toward the camera along wo.
    const double phase = HenyeyGreenstein(Dot(-ls.wi, wo), g);
    f = RGB(phase);
    scatter_pdf = phase;
  }
  if (f.IsBlack()) return RGB(0);

  const Ray shadow =
      ls.delta ? Ray{origin, ls.wi, ls.distance} : ShadowRayBetween(p, material ? n : Vec3(), ls.p, ls.n);
  const RGB tr = ShadowTransmittance(scene_, shadow.o, shadow.d, shadow.tmax, stack);
  if (tr.IsBlack()) return RGB(0);
  const double light_pdf = ls.pdf * select_pdf;
  const double mis = ls.delta ? 1.0 : PowerHeuristic(light_pdf, scatter_pdf);
  return f * tr * ls.radiance * (mis / light_pdf);
}

void VolPathIntegrator::TracePath(int pixel, double x, double y, Rng& rng, PassImage& image) const {
  Ray ray = scene_.camera.GenerateRay(x, y);
  MediumStack stack(scene_.camera_medium);
  RGB beta(1.0);
  double eta_scale = 1.0;  // undoes the radiance 1/eta^2 factors for Russian roulette
  int order = 0;           // volume scattering events so far
  int depth = 0;           // scattering events so far (surface + volume)
  // State of the last scattering vertex for MIS when a sampled ray hits a light.
  bool specular = true;
  double scatter_pdf = 0;
  Vec3 last_vertex = ray.o;
  const bool has_lights = !scene_.lights.empty();

  auto add = [&](const RGB& value) {
    if (OrderInRange(order)) image.AddContribution(pixel, order, value);
  };

  while (true) {
    SurfaceHit hit;
    const bool found = scene_.Intersect(ray, &hit);
    const double tmax = found ? hit.t : kInf;

    const int medium_index = stack.Current();
    if (medium_index >= 0) {
      const Medium& medium = scene_.media[size_t(medium_index)];
      const FreeFlight flight = SampleFreeFlight(medium, tmax, rng);
      beta *= flight.weight;
      if (beta.IsBlack()) break;
      if (flight.scattered) {
        ++order;
        ++depth;
        if (OrderBeyondRange(order) || (max_depth_ >= 0 && depth > max_depth_)) break;
        const Vec3 p = ray.At(flight.t);
        const Vec3 wo = -ray.d;
        if (nee_ && has_lights && OrderInRange(order))
          add(beta * EstimateDirect(p, Vec3(), wo, nullptr, medium.g, stack, rng));
        const Vec3 wi = SampleHenyeyGreenstein(ray.d, medium.g, {rng.Uniform(), rng.Uniform()});
        specular = false;
        scatter_pdf = HenyeyGreenstein(Dot(ray.d, wi), medium.g);  // phase weight p / pdf = 1
        last_vertex = p;
        ray = Ray{p, wi, kInf};
        if (depth >= rr_depth_ && !SurviveRussianRoulette((beta * eta_scale).MaxComponent(), rng, beta))
          break;
        continue;
      }
    }
    if (!found) break;  // no environment emission

    const Shape& shape = scene_.shapes[size_t(hit.shape)];
    const Material& material = scene_.materials[size_t(shape.material)];

    // Emission reached by sampling.
    if (!shape.emission.IsBlack()) {
      const RGB le = AreaLightEmitted(shape, hit.n, -ray.d);
      if (!le.IsBlack()) {
        double mis = 1.0;
        if (nee_ && !specular) {
          const Light& light = scene_.lights[size_t(scene_.shape_light[size_t(hit.shape)])];
          const double light_pdf =
              AreaLightPdf(light, last_vertex, hit.p, hit.n) / double(scene_.lights.size());
          mis = PowerHeuristic(scatter_pdf, light_pdf);
        }
        add(beta * le * mis);
      }
    }

    if (material.type == MaterialType::kNull) {
      // Index-matched boundary: only the medium changes; the MIS state of the
      // last scattering vertex stays valid.
      stack.Cross(scene_, hit.shape, hit.n, ray.d);
      ray = Ray{hit.p + ray.d * SurfaceEpsilon(hit.p), ray.d, kInf};
      continue;
    }

    ++depth;
    if (max_depth_ >= 0 && depth > max_depth_) break;
    const Vec3 wo = -ray.d;
    if (nee_ && has_lights && !IsSpecular(material))
      add(beta * EstimateDirect(hit.p, hit.n, wo, &material, 0, stack, rng));

    const double u_lobe = rng.Uniform();
    const Point2 u{rng.Uniform(), rng.Uniform()};
    const auto bs = SampleBsdf(material, wo, hit.n, u_lobe, u, TransportMode::kRadiance);
    if (!bs) break;
    beta *= bs->weight;
    if (bs->transmitted) {
      stack.Cross(scene_, hit.shape, hit.n, bs->wi);
      if (material.type == MaterialType::kDielectric) {
        const double eta = Dot(wo, hit.n) > 0 ? material.ior : 1.0 / material.ior;
        eta_scale *= eta * eta;
      }
    }
    specular = bs->specular;
    scatter_pdf = bs->pdf;
    last_vertex = hit.p;
    ray = Ray{OffsetRayOrigin(hit.p, hit.n, bs->wi), bs->wi, kInf};
    if (beta.IsBlack()) break;
    if (depth >= rr_depth_ && !SurviveRussianRoulette((beta * eta_scale).MaxComponent(), rng, beta)) break;
  }
}

}  // namespace haze
