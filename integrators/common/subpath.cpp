#include "integrators/common/subpath.h"

#include "integrators/common/path_params.h"

namespace haze {

SubpathSampler::SubpathSampler(const Scene& scene, const Options& options)
    : scene_(scene), options_(options), camera_stack_(MediumStackAt(scene, scene.camera.eye)) {
  for (const Light& light : scene.lights)
    light_stacks_.push_back(light.type == LightType::kArea ? MediumStack(scene.camera_medium)
                                                           : MediumStackAt(scene, light.position));
  light_select_pdf_ = scene.lights.empty() ? 0 : 1.0 / double(scene.lights.size());
}

double SubpathSampler::ConvertDensity(double pdf_dir, const PathVertex& from, const Vec3& to_p,
                                      const Vec3& to_n) {
  const Vec3 d = to_p - from.p;
  const double dist2 = LengthSquared(d);
  if (dist2 == 0) return 0;
  double pdf = pdf_dir / dist2;
  if (!IsZero(to_n)) pdf *= std::abs(Dot(to_n, d)) / std::sqrt(dist2);
  return pdf;
}

double SubpathSampler::CameraPdfDir(const Vec3& w) const {
  const Camera& cam = scene_.camera;
  const Vec3 local = cam.frame.ToLocal(w);
  if (local.z <= 0) return 0;
  const double sx = local.x / (local.z * cam.half_w), sy = local.y / (local.z * cam.half_h);
  if (sx < -1 || sx >= 1 || sy <= -1 || sy > 1) return 0;
  const double cos_theta = local.z;  // w is unit
  // Directions over the whole image (one light path per pixel matches one
  // camera sample per pixel, so whole-image densities compare directly).
  return 1.0 / (4.0 * cam.half_w * cam.half_h * cos_theta * cos_theta * cos_theta);
}

double SubpathSampler::LightOriginPdf(const PathVertex& v) const {
  const int light = scene_.shape_light[size_t(v.shape)];
  return light < 0 ? 0 : light_select_pdf_ / scene_.lights[size_t(light)].area;
}

double SubpathSampler::EmissionPdfDir(const PathVertex& v, const Vec3& w) const {
  const Shape& shape = scene_.shapes[size_t(v.shape)];
  const Vec3 emit_n = shape.emit_front ? v.n : -v.n;
  return CosineHemispherePdf(Dot(emit_n, w));
}

double SubpathSampler::PdfDir(const PathVertex& v, const PathVertex* prev, const Vec3& w) const {
  switch (v.type) {
    case PathVertex::Type::kCamera:
      return CameraPdfDir(w);
    case PathVertex::Type::kLight: {
      const Light& light = scene_.lights[size_t(v.light)];
      if (light.type == LightType::kArea) return CosineHemispherePdf(Dot(v.n, w));
      if (light.type == LightType::kPoint) return UniformSpherePdf();
      return Dot(w, light.direction) > light.cos_total_width ? UniformConePdf(light.cos_total_width) : 0;
    }
    case PathVertex::Type::kSurface: {
      if (!prev) return 0;
      const Material& m = scene_.materials[size_t(scene_.shapes[size_t(v.shape)].material)];
      return PdfBsdf(m, Normalize(prev->p - v.p), w, v.n);
    }
    case PathVertex::Type::kMedium:
      return prev ? HenyeyGreenstein(Dot(Normalize(v.p - prev->p), w), v.g) : 0;
  }
  return 0;
}

double SubpathSampler::PdfDirs(const PathVertex& v, const Vec3& w_in, const Vec3& w_out) const {
  if (v.type == PathVertex::Type::kMedium) return HenyeyGreenstein(Dot(w_in, w_out), v.g);
  if (v.type != PathVertex::Type::kSurface) return 0;
  const Material& m = scene_.materials[size_t(scene_.shapes[size_t(v.shape)].material)];
  return PdfBsdf(m, -w_in, w_out, v.n);
}

double SubpathSampler::Pdf(const PathVertex& v, const PathVertex* prev, const PathVertex& next) const {
  const Vec3 d = next.p - v.p;
  if (IsZero(d)) return 0;
  return ConvertDensity(PdfDir(v, prev, Normalize(d)), v, next);
}

RGB SubpathSampler::ScatterDirs(const PathVertex& v, const Vec3& w_in, const Vec3& w_out) const {
  if (v.type == PathVertex::Type::kMedium) return RGB(HenyeyGreenstein(Dot(w_in, w_out), v.g));
  const Material& m = scene_.materials[size_t(scene_.shapes[size_t(v.shape)].material)];
  return EvalBsdf(m, -w_in, w_out, v.n);
}

RGB SubpathSampler::Scatter(const PathVertex& v, const PathVertex& prev, const Vec3& w_next) const {
  return ScatterDirs(v, Normalize(v.p - prev.p), w_next);
}

int SubpathSampler::RandomWalk(Ray ray, RGB beta, double pdf_dir, MediumStack stack, TransportMode mode,
                               Rng& rng, std::vector<PathVertex>& path, int max_vertices,
                               std::vector<WalkPiece>* pieces) const {
  const double beta_start = beta.MaxComponent();
  // Forward densities are this side's beams, reverse ones the other side's.
  const bool light_side = mode == TransportMode::kImportance;
  const bool short_fwd = light_side ? options_.short_photon_beams : options_.short_query_beams;
  const bool short_rev = light_side ? options_.short_query_beams : options_.short_photon_beams;
  double pdf_fwd_dir = pdf_dir;
  FlightSegment segment;  // from the last vertex
  // The new vertex v closes the segment: its forward densities take the
  // segment's flight toward it, its predecessor's reverse ones the flight back.
  auto close_segment = [&](PathVertex& v) {
    PathVertex& prev = path.back();
    const bool v_medium = v.is_medium(), prev_medium = prev.is_medium();
    const double base = ConvertDensity(pdf_fwd_dir, prev, v);
    v.pdf_fwd = base * segment.Density(true, v_medium);
    if (v_medium) v.beam_ratio_fwd = segment.BeamRatio(true, short_fwd);
    prev.flight_rev = segment.Density(false, prev_medium);
    if (prev_medium) prev.beam_ratio_rev = segment.BeamRatio(false, short_rev);
    segment.count = 0;
  };
  // The reverse density of the vertex before the last, once the last one's direction density is known.
  auto set_reverse = [&](double pdf_rev_dir) {
    PathVertex& prev = path[path.size() - 2];
    prev.pdf_rev = ConvertDensity(pdf_rev_dir, path.back(), prev) * prev.flight_rev;
  };
  while (int(path.size()) < max_vertices) {
    SurfaceHit hit;
    const bool found = scene_.Intersect(ray, &hit);
    const int medium_index = stack.Current();
    if (medium_index >= 0) {
      const Medium& medium = scene_.media[size_t(medium_index)];
      const FreeFlight flight = SampleFreeFlight(medium, found ? hit.t : kInf, rng);
      if (pieces) {
        WalkPiece w;
        w.vertex = int(path.size()) - 1;
        w.o = ray.o;
        w.d = ray.d;
        w.t_end = found ? hit.t : kInf;
        w.t_event = flight.scattered ? flight.t : kInf;
        w.medium = medium_index;
        w.beta = beta;
        w.first = segment.count == 0;
        w.start_medium = path.back().is_medium();
        for (int k = 0; k < segment.count; ++k) {
          const auto& piece = segment.pieces[size_t(k)];
          w.pass_before *= piece.pass;
          w.rev_before *= k == 0 && w.start_medium ? piece.event : piece.pass;
        }
        if (segment.count > 0 && w.start_medium)
          w.start_beam_ratio = (short_rev ? segment.pieces[0].pass : 1.0) / segment.pieces[0].event;
        w.pdf_dir = pdf_fwd_dir;
        w.stack = stack;
        pieces->push_back(w);
      }
      if (flight.scattered || found) segment.Add(medium, flight.transmittance);
      beta *= flight.weight;
      if (beta.IsBlack()) break;
      if (flight.scattered) {
        PathVertex v;
        v.type = PathVertex::Type::kMedium;
        v.p = ray.At(flight.t);
        v.beta = beta;
        v.g = medium.g;
        v.medium = medium_index;
        v.stack = stack;
        v.order = path.back().order + 1;
        close_segment(v);
        path.push_back(v);
        if (options_.max_order >= 0 && v.order > options_.max_order) break;
        const Vec3 wi = SampleHenyeyGreenstein(ray.d, medium.g, {rng.Uniform(), rng.Uniform()});
        pdf_fwd_dir = HenyeyGreenstein(Dot(ray.d, wi), medium.g);  // also the reverse density
        set_reverse(pdf_fwd_dir);
        ray = Ray{v.p, wi, kInf};
        if (int(path.size()) - 1 >= options_.rr_depth &&
            !SurviveRussianRoulette(beta.MaxComponent() / beta_start, rng, beta))
          break;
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
    PathVertex v;
    v.type = PathVertex::Type::kSurface;
    v.p = hit.p;
    v.n = hit.n;
    v.beta = beta;
    v.shape = hit.shape;
    v.stack = stack;
    v.order = path.back().order;
    v.delta = IsSpecular(material);
    close_segment(v);
    path.push_back(v);
    const Vec3 wo = -ray.d;
    const double u_lobe = rng.Uniform();
    const auto bs = SampleBsdf(material, wo, hit.n, u_lobe, {rng.Uniform(), rng.Uniform()}, mode);
    if (!bs) break;
    double pdf_rev_dir = 0;
    if (bs->specular) {
      pdf_fwd_dir = 0;  // delta: the ratio walk skips it
    } else {
      pdf_fwd_dir = bs->pdf;
      pdf_rev_dir = PdfBsdf(material, bs->wi, wo, hit.n);
    }
    set_reverse(pdf_rev_dir);
    beta *= bs->weight;
    if (beta.IsBlack()) break;
    if (bs->transmitted) stack.Cross(scene_, hit.shape, hit.n, bs->wi);
    ray = Ray{OffsetRayOrigin(hit.p, hit.n, bs->wi), bs->wi, kInf};
    if (int(path.size()) - 1 >= options_.rr_depth &&
        !SurviveRussianRoulette(beta.MaxComponent() / beta_start, rng, beta))
      break;
  }
  return int(path.size());
}

int SubpathSampler::CameraSubpath(const Ray& ray, Rng& rng, std::vector<PathVertex>& path,
                                  std::vector<WalkPiece>* pieces) const {
  path.clear();
  PathVertex c;
  c.type = PathVertex::Type::kCamera;
  c.p = scene_.camera.eye;
  c.beta = RGB(1.0);  // W / pdf = 1 for a ray through its own pixel
  c.pdf_fwd = 1;
  c.stack = camera_stack_;
  path.push_back(c);
  return RandomWalk(ray, RGB(1.0), CameraPdfDir(ray.d), camera_stack_, TransportMode::kRadiance, rng, path,
                    options_.max_depth + 2, pieces);
}

int SubpathSampler::LightSubpath(Rng& rng, std::vector<PathVertex>& path,
                                 std::vector<WalkPiece>* pieces) const {
  path.clear();
  if (scene_.lights.empty()) return 0;
  const int light_index = int(rng.UniformInt(uint32_t(scene_.lights.size())));
  const Light& light = scene_.lights[size_t(light_index)];
  LightEmission em;
  const Point2 u_pos{rng.Uniform(), rng.Uniform()}, u_dir{rng.Uniform(), rng.Uniform()};
  if (!SampleLightEmission(light, scene_.shapes, Vec3(), 0, u_pos, u_dir, &em)) return 0;
  PathVertex l;
  l.type = PathVertex::Type::kLight;
  l.p = em.p;
  l.n = em.n;
  l.light = light_index;
  l.delta_light = light.IsDelta();
  l.pdf_fwd = light_select_pdf_ * em.pdf_pos;
  MediumStack stack = light_stacks_[size_t(light_index)];
  Vec3 origin = em.p;
  if (light.type == LightType::kArea) {
    origin = OffsetRayOrigin(em.p, em.n, em.d);
    stack = MediumStackAt(scene_, origin);
  }
  l.stack = stack;
  path.push_back(l);
  return RandomWalk(Ray{origin, em.d, kInf}, em.beta / light_select_pdf_, em.pdf_dir, stack,
                    TransportMode::kImportance, rng, path, options_.max_depth + 1, pieces);
}

RGB SubpathSampler::NextEvent(const PathVertex& pt, const PathVertex& pt_minus, Rng& rng, PathVertex* sampled,
                              ConnectionDensities* conn) const {
  if (scene_.lights.empty()) return RGB(0);
  const int li = int(rng.UniformInt(uint32_t(scene_.lights.size())));
  const Light& light = scene_.lights[size_t(li)];
  LightSample ls;
  if (!SampleLight(light, scene_.shapes, pt.p, {rng.Uniform(), rng.Uniform()}, &ls)) return RGB(0);
  const RGB f = Scatter(pt, pt_minus, ls.wi) * (pt.oriented() ? std::abs(Dot(ls.wi, pt.n)) : 1.0);
  if (f.IsBlack()) return RGB(0);
  const Vec3 origin = pt.oriented() ? OffsetRayOrigin(pt.p, pt.n, ls.wi) : pt.p;
  const Ray shadow = ls.delta ? Ray{origin, ls.wi, ls.distance} : ShadowRayBetween(pt.p, pt.n, ls.p, ls.n);
  const RGB tr = ConnectionTransmittance(shadow, pt.stack, pt.is_medium(), false, conn, false);
  if (tr.IsBlack()) return RGB(0);
  sampled->type = PathVertex::Type::kLight;
  sampled->p = ls.p;
  sampled->light = li;
  sampled->delta_light = light.IsDelta();
  if (light.type == LightType::kArea) {
    const Shape& shape = scene_.shapes[size_t(light.shape)];
    sampled->n = shape.emit_front ? ls.n : -ls.n;
    sampled->pdf_fwd = light_select_pdf_ / light.area;
  } else {
    sampled->pdf_fwd = light_select_pdf_;
  }
  return pt.beta * f * tr * ls.radiance / (ls.pdf * light_select_pdf_);
}

RGB SubpathSampler::CameraConnection(const PathVertex* light, int s, Camera::Connection* connection,
                                     ConnectionDensities* conn) const {
  const PathVertex& qs = light[s - 1];
  if (qs.delta || (s == 1 && qs.delta_light)) return RGB(0);
  Camera::Connection& c = *connection;
  if (!scene_.camera.Connect(qs.p, &c)) return RGB(0);
  RGB f;
  if (s == 1) {
    const double cos_l = Dot(c.wi, qs.n);
    if (cos_l <= 0) return RGB(0);
    f = scene_.shapes[size_t(scene_.lights[size_t(qs.light)].shape)].emission * (cos_l / qs.pdf_fwd);
  } else {
    f = qs.beta * Scatter(qs, light[s - 2], c.wi) * (qs.oriented() ? std::abs(Dot(c.wi, qs.n)) : 1.0);
  }
  if (f.IsBlack()) return RGB(0);
  const Vec3 origin = qs.oriented() ? OffsetRayOrigin(qs.p, qs.n, c.wi) : qs.p;
  const RGB tr =
      ConnectionTransmittance(Ray{origin, c.wi, c.distance}, qs.stack, qs.is_medium(), false, conn, true);
  return tr.IsBlack() ? RGB(0) : f * tr * c.importance;
}

RGB SubpathSampler::ConnectionTransmittance(const Ray& ray, MediumStack stack, bool from_medium_vertex,
                                            bool to_medium_vertex, ConnectionDensities* conn,
                                            bool from_light_side) const {
  FlightSegment segment;
  const RGB tr = ShadowTransmittance(scene_, ray.o, ray.d, ray.tmax, stack,
                                     [&](const Medium& m, const RGB& piece) { segment.Add(m, piece); });
  if (tr.IsBlack()) return tr;
  const double toward_to = segment.Density(true, to_medium_vertex);
  const double toward_from = segment.Density(false, from_medium_vertex);
  // Reaching the light-side end is the camera side's sampling (query beams), and vice versa.
  const bool short_to = from_light_side ? options_.short_photon_beams : options_.short_query_beams;
  const bool short_from = from_light_side ? options_.short_query_beams : options_.short_photon_beams;
  const double ratio_to = to_medium_vertex ? segment.BeamRatio(true, short_to) : 0;
  const double ratio_from = from_medium_vertex ? segment.BeamRatio(false, short_from) : 0;
  conn->toward_light_end = from_light_side ? toward_from : toward_to;
  conn->toward_camera_end = from_light_side ? toward_to : toward_from;
  conn->beam_ratio_light_end = from_light_side ? ratio_from : ratio_to;
  conn->beam_ratio_camera_end = from_light_side ? ratio_to : ratio_from;
  return tr;
}

}  // namespace haze
