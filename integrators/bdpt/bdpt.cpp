#include "integrators/bdpt/bdpt.h"

#include <array>
#include <stdexcept>

#include "integrators/common/media_sampling.h"
#include "integrators/common/path_params.h"

namespace haze {

namespace {
constexpr uint64_t kLightStreamBit = uint64_t(1) << 62;

struct BdptState final : PassState {
  std::vector<std::vector<BdptIntegrator::Splat>> tiles;  // t = 1 splats, per tile
};

// The media a segment between two vertices crosses, in order (vacuum parts
// left out: their free-flight density is 1). 64 pieces, as many as a shadow
// ray may cross; beyond that (pathological nesting) pieces are ignored.
struct Segment {
  struct Piece {
    double pass, event;  // free-flight densities: through the piece, or an event at its end
  };
  std::array<Piece, 64> pieces;
  int count = 0;
  void Add(const Medium& m, const RGB& transmittance) {
    if (count < int(pieces.size()))
      pieces[size_t(count++)] = {FreeFlightDensity(m, transmittance, false),
                                 FreeFlightDensity(m, transmittance, true)};
  }
  // Density of free-flight sampling over the segment toward its end (or,
  // reversed, toward its start), ending with an event when that end is a
  // medium vertex and passing through otherwise.
  double Density(bool toward_end, bool end_is_medium) const {
    double d = 1;
    for (int k = 0; k < count; ++k) {
      const bool at_end = toward_end ? k == count - 1 : k == 0;
      d *= at_end && end_is_medium ? pieces[size_t(k)].event : pieces[size_t(k)].pass;
    }
    return d;
  }
};
}  // namespace

struct BdptIntegrator::Vertex {
  enum class Type : uint8_t { kCamera, kLight, kSurface, kMedium };
  Type type = Type::kSurface;
  bool delta = false;        // specular surface: never a connection end
  bool delta_light = false;  // light vertex of a point or spot light
  Vec3 p;
  Vec3 n;  // surface: modelled normal; area light: emitting side; zero otherwise
  RGB beta;
  double pdf_fwd = 0, pdf_rev = 0;  // area (oriented points) or volume (others) measure
  // Free-flight density of reaching this vertex from the next one on its
  // subpath (the reverse walk over that segment), part of pdf_rev.
  double flight_rev = 1;
  int shape = -1, light = -1;
  double g = 0;   // medium vertices
  int order = 0;  // medium vertices on this subpath up to and including this one
  MediumStack stack;
  bool oriented() const { return !IsZero(n); }
};

struct BdptIntegrator::Subpaths {
  std::vector<Vertex> camera, light;
};

std::vector<ParamSpec> BdptIntegrator::Params() {
  using T = ParamSpec::Type;
  std::vector<ParamSpec> params = PathLengthParams();
  // Whole-string assignments (GCC 12 warns falsely, -Wrestrict, on short literal assigns here).
  params[0].default_value = std::string("32");  // connections cost O(s t): bounded by default
  params[0].lo = 0;
  params[0].doc = std::string("maximum scattering events (surface + volume) of a full path");
  params[1].default_value = std::string("8");
  params.push_back({"mis",
                    T::kChoice,
                    "power",
                    0,
                    0,
                    {"power", "balance", "none"},
                    "MIS heuristic over strategies (none: equal weights, for debugging)"});
  params.push_back({"strategy_s",
                    T::kInt,
                    "-1",
                    -1,
                    1e6,
                    {},
                    "debug: only strategies with this many light vertices, unweighted (-1: all)"});
  params.push_back({"strategy_t",
                    T::kInt,
                    "-1",
                    -1,
                    1e6,
                    {},
                    "debug: only strategies with this many camera vertices, unweighted (-1: all)"});
  return params;
}

BdptIntegrator::BdptIntegrator(const Scene& scene, const RenderSettings& settings,
                               const IntegratorParams& params)
    : Integrator(scene, settings),
      max_depth_(params.Int("max_depth")),
      rr_depth_(params.Int("rr_depth")),
      only_s_(params.Int("strategy_s")),
      only_t_(params.Int("strategy_t")),
      camera_stack_(MediumStackAt(scene, scene.camera.eye)) {
  const std::string& mis = params.Choice("mis");
  mis_ = mis == "power" ? Mis::kPower : (mis == "balance" ? Mis::kBalance : Mis::kNone);
  if (scene.camera.type != Camera::Type::kPerspective)
    throw std::invalid_argument("bdpt: only perspective cameras are supported (scene " + scene.file + ")");
  for (const Light& light : scene.lights) {
    if (light.type == LightType::kDirectional)
      throw std::invalid_argument("bdpt: directional lights are not supported (scene " + scene.file + ")");
    light_stacks_.push_back(light.type == LightType::kArea ? MediumStack(scene.camera_medium)
                                                           : MediumStackAt(scene, light.position));
  }
  light_select_pdf_ = scene.lights.empty() ? 0 : 1.0 / double(scene.lights.size());
}

std::unique_ptr<PassState> BdptIntegrator::CreatePassState() const {
  auto state = std::make_unique<BdptState>();
  state->tiles.resize(size_t(settings_.NumTiles()));
  return state;
}

void BdptIntegrator::FinishPass(int64_t, PassState* state, PassImage& image) const {
  for (const auto& tile : static_cast<BdptState*>(state)->tiles)
    for (const Splat& s : tile) image.AddContribution(s.pixel, s.order, s.value);
}

void BdptIntegrator::RenderTile(const Tile& tile, int64_t pass, const PassState* state,
                                PassImage& image) const {
  // Each tile owns its splat list; the state is shared but the entries are disjoint.
  auto& splats = const_cast<BdptState*>(static_cast<const BdptState*>(state))->tiles[size_t(tile.index)];
  splats.clear();
  Subpaths paths;
  paths.camera.reserve(size_t(max_depth_ + 2));
  paths.light.reserve(size_t(max_depth_ + 1));
  const int width = settings_.layout.width();
  for (int y = tile.y0; y < tile.y1; ++y)
    for (int x = tile.x0; x < tile.x1; ++x) TracePixel(y * width + x, x, y, pass, paths, image, splats);
}

double BdptIntegrator::ConvertDensity(double pdf_dir, const Vertex& from, const Vertex& to) const {
  const Vec3 d = to.p - from.p;
  const double dist2 = LengthSquared(d);
  if (dist2 == 0) return 0;
  double pdf = pdf_dir / dist2;
  if (to.oriented()) pdf *= std::abs(Dot(to.n, d)) / std::sqrt(dist2);
  return pdf;
}

double BdptIntegrator::CameraPdfDir(const Vec3& w) const {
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

double BdptIntegrator::LightOriginPdf(const Vertex& v) const {
  const int light = scene_.shape_light[size_t(v.shape)];
  return light < 0 ? 0 : light_select_pdf_ / scene_.lights[size_t(light)].area;
}

// Density, in the measure of `next`, with which the walk leaving v (reached
// from prev) samples next.
double BdptIntegrator::Pdf(const Vertex& v, const Vertex* prev, const Vertex& next) const {
  const Vec3 w = Normalize(next.p - v.p);
  double pdf_dir = 0;
  switch (v.type) {
    case Vertex::Type::kCamera:
      pdf_dir = CameraPdfDir(w);
      break;
    case Vertex::Type::kLight: {
      const Light& light = scene_.lights[size_t(v.light)];
      if (light.type == LightType::kArea) {
        pdf_dir = CosineHemispherePdf(Dot(v.n, w));
      } else if (light.type == LightType::kPoint) {
        pdf_dir = UniformSpherePdf();
      } else {
        pdf_dir = Dot(w, light.direction) > light.cos_total_width ? UniformConePdf(light.cos_total_width) : 0;
      }
      break;
    }
    case Vertex::Type::kSurface: {
      const Material& m = scene_.materials[size_t(scene_.shapes[size_t(v.shape)].material)];
      if (prev) pdf_dir = PdfBsdf(m, Normalize(prev->p - v.p), w, v.n);
      break;
    }
    case Vertex::Type::kMedium:
      if (prev) pdf_dir = HenyeyGreenstein(Dot(Normalize(v.p - prev->p), w), v.g);
      break;
  }
  return ConvertDensity(pdf_dir, v, next);
}

// f (BSDF or phase, no cosine) for light arriving from prev and leaving along w_next.
RGB BdptIntegrator::Scatter(const Vertex& v, const Vertex& prev, const Vec3& w_next) const {
  if (v.type == Vertex::Type::kMedium)
    return RGB(HenyeyGreenstein(Dot(Normalize(v.p - prev.p), w_next), v.g));
  const Material& m = scene_.materials[size_t(scene_.shapes[size_t(v.shape)].material)];
  return EvalBsdf(m, Normalize(prev.p - v.p), w_next, v.n);
}

int BdptIntegrator::RandomWalk(Ray ray, RGB beta, double pdf_dir, MediumStack stack, TransportMode mode,
                               Rng& rng, std::vector<Vertex>& path, int max_vertices) const {
  const double beta_start = beta.MaxComponent();
  double pdf_fwd_dir = pdf_dir;
  Segment segment;  // from the last vertex
  // Free-flight densities of the segment just closed by the new vertex v:
  // forward into v's pdf_fwd, reverse into its predecessor's pdf_rev.
  auto close_segment = [&](Vertex& v) {
    Vertex& prev = path.back();
    v.pdf_fwd *= segment.Density(true, v.type == Vertex::Type::kMedium);
    prev.flight_rev = segment.Density(false, prev.type == Vertex::Type::kMedium);
    segment.count = 0;
  };
  while (int(path.size()) < max_vertices) {
    SurfaceHit hit;
    const bool found = scene_.Intersect(ray, &hit);
    const int medium_index = stack.Current();
    if (medium_index >= 0) {
      const Medium& medium = scene_.media[size_t(medium_index)];
      const FreeFlight flight = SampleFreeFlight(medium, found ? hit.t : kInf, rng);
      if (flight.scattered || found) segment.Add(medium, flight.transmittance);
      beta *= flight.weight;
      if (beta.IsBlack()) break;
      if (flight.scattered) {
        Vertex v;
        v.type = Vertex::Type::kMedium;
        v.p = ray.At(flight.t);
        v.beta = beta;
        v.g = medium.g;
        v.stack = stack;
        v.order = path.back().order + 1;
        v.pdf_fwd = ConvertDensity(pdf_fwd_dir, path.back(), v);
        close_segment(v);
        path.push_back(v);
        if (OrderBeyondRange(v.order)) break;
        const Vec3 wi = SampleHenyeyGreenstein(ray.d, medium.g, {rng.Uniform(), rng.Uniform()});
        pdf_fwd_dir = HenyeyGreenstein(Dot(ray.d, wi), medium.g);  // also the reverse density
        Vertex& prev = path[path.size() - 2];
        prev.pdf_rev = ConvertDensity(pdf_fwd_dir, path.back(), prev) * prev.flight_rev;
        ray = Ray{v.p, wi, kInf};
        if (int(path.size()) - 1 >= rr_depth_ &&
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
    Vertex v;
    v.type = Vertex::Type::kSurface;
    v.p = hit.p;
    v.n = hit.n;
    v.beta = beta;
    v.shape = hit.shape;
    v.stack = stack;
    v.order = path.back().order;
    v.delta = IsSpecular(material);
    v.pdf_fwd = ConvertDensity(pdf_fwd_dir, path.back(), v);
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
    Vertex& prev = path[path.size() - 2];
    prev.pdf_rev = ConvertDensity(pdf_rev_dir, path.back(), prev) * prev.flight_rev;
    beta *= bs->weight;
    if (beta.IsBlack()) break;
    if (bs->transmitted) stack.Cross(scene_, hit.shape, hit.n, bs->wi);
    ray = Ray{OffsetRayOrigin(hit.p, hit.n, bs->wi), bs->wi, kInf};
    if (int(path.size()) - 1 >= rr_depth_ &&
        !SurviveRussianRoulette(beta.MaxComponent() / beta_start, rng, beta))
      break;
  }
  return int(path.size());
}

int BdptIntegrator::CameraSubpath(const Ray& ray, Rng& rng, std::vector<Vertex>& path) const {
  path.clear();
  Vertex c;
  c.type = Vertex::Type::kCamera;
  c.p = scene_.camera.eye;
  c.beta = RGB(1.0);  // W / pdf = 1 for a ray through its own pixel
  c.pdf_fwd = 1;
  c.stack = camera_stack_;
  path.push_back(c);
  return RandomWalk(ray, RGB(1.0), CameraPdfDir(ray.d), camera_stack_, TransportMode::kRadiance, rng, path,
                    max_depth_ + 2);
}

int BdptIntegrator::LightSubpath(Rng& rng, std::vector<Vertex>& path) const {
  path.clear();
  if (scene_.lights.empty()) return 0;
  const int light_index = int(rng.UniformInt(uint32_t(scene_.lights.size())));
  const Light& light = scene_.lights[size_t(light_index)];
  LightEmission em;
  const Point2 u_pos{rng.Uniform(), rng.Uniform()}, u_dir{rng.Uniform(), rng.Uniform()};
  if (!SampleLightEmission(light, scene_.shapes, Vec3(), 0, u_pos, u_dir, &em)) return 0;
  Vertex l;
  l.type = Vertex::Type::kLight;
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
                    TransportMode::kImportance, rng, path, max_depth_ + 1);
}

double BdptIntegrator::MisWeight(std::vector<Vertex>& light, std::vector<Vertex>& camera,
                                 const Vertex* sampled, int s, int t, const ConnectionDensities& conn) const {
  if (s + t == 2) return 1;
  // The strategy's sampled endpoint replaces the subpath's own (s = 1, t = 1).
  Vertex saved_end;
  bool pushed_light = false;
  if (s == 1) {
    if (light.empty()) {
      light.push_back(*sampled);
      pushed_light = true;
    } else {
      saved_end = light[0];
      light[0] = *sampled;
    }
  } else if (t == 1) {
    saved_end = camera[0];
    camera[0] = *sampled;
  }
  Vertex* qs = s > 0 ? &light[size_t(s - 1)] : nullptr;
  Vertex* pt = t > 0 ? &camera[size_t(t - 1)] : nullptr;
  Vertex* qs_minus = s > 1 ? &light[size_t(s - 2)] : nullptr;
  Vertex* pt_minus = t > 1 ? &camera[size_t(t - 2)] : nullptr;
  const double old_pt = pt ? pt->pdf_rev : 0, old_ptm = pt_minus ? pt_minus->pdf_rev : 0;
  const double old_qs = qs ? qs->pdf_rev : 0, old_qsm = qs_minus ? qs_minus->pdf_rev : 0;

  // Densities of the connection vertices as the other side would sample them.
  if (pt) pt->pdf_rev = s > 0 ? Pdf(*qs, qs_minus, *pt) * conn.toward_camera_end : LightOriginPdf(*pt);
  if (pt_minus) {
    if (s > 0) {
      pt_minus->pdf_rev = Pdf(*pt, qs, *pt_minus) * pt_minus->flight_rev;
    } else {  // pt is on an emitter: its emission density toward pt_minus
      const Shape& shape = scene_.shapes[size_t(pt->shape)];
      const Vec3 emit_n = shape.emit_front ? pt->n : -pt->n;
      pt_minus->pdf_rev =
          ConvertDensity(CosineHemispherePdf(Dot(emit_n, Normalize(pt_minus->p - pt->p))), *pt, *pt_minus) *
          pt_minus->flight_rev;
    }
  }
  if (qs) qs->pdf_rev = Pdf(*pt, pt_minus, *qs) * conn.toward_light_end;
  if (qs_minus) qs_minus->pdf_rev = Pdf(*qs, pt, *qs_minus) * qs_minus->flight_rev;

  auto remap = [&](double pdf) {
    const double x = pdf != 0 ? pdf : 1.0;
    return mis_ == Mis::kPower ? x * x : x;
  };
  double sum = 0, ri = 1;
  for (int i = t - 1; i > 0; --i) {
    ri *= mis_ == Mis::kNone ? 1.0 : remap(camera[size_t(i)].pdf_rev) / remap(camera[size_t(i)].pdf_fwd);
    if (!camera[size_t(i)].delta && !camera[size_t(i - 1)].delta) sum += ri;
  }
  ri = 1;
  for (int i = s - 1; i >= 0; --i) {
    ri *= mis_ == Mis::kNone ? 1.0 : remap(light[size_t(i)].pdf_rev) / remap(light[size_t(i)].pdf_fwd);
    const bool delta_before = i > 0 ? light[size_t(i - 1)].delta : light[0].delta_light;
    if (!light[size_t(i)].delta && !delta_before) sum += ri;
  }

  if (pt) pt->pdf_rev = old_pt;
  if (pt_minus) pt_minus->pdf_rev = old_ptm;
  if (qs) qs->pdf_rev = old_qs;
  if (qs_minus) qs_minus->pdf_rev = old_qsm;
  if (pushed_light) {
    light.pop_back();
  } else if (s == 1) {
    light[0] = saved_end;
  } else if (t == 1) {
    camera[0] = saved_end;
  }
  return 1.0 / (1.0 + sum);
}

double BdptIntegrator::Weight(std::vector<Vertex>& light, std::vector<Vertex>& camera, const Vertex* sampled,
                              int s, int t, const ConnectionDensities& conn) const {
  // A strategy chosen on its own is an unbiased estimator of its path class.
  if (only_s_ >= 0 || only_t_ >= 0) return 1;
  return MisWeight(light, camera, sampled, s, t, conn);
}

RGB BdptIntegrator::ConnectionTransmittance(const Ray& ray, MediumStack stack, bool from_medium_vertex,
                                            bool to_medium_vertex, ConnectionDensities* conn,
                                            bool from_light_side) const {
  Segment segment;
  const RGB tr = ShadowTransmittance(scene_, ray.o, ray.d, ray.tmax, stack,
                                     [&](const Medium& m, const RGB& piece) { segment.Add(m, piece); });
  if (tr.IsBlack()) return tr;
  const double toward_to = segment.Density(true, to_medium_vertex);
  const double toward_from = segment.Density(false, from_medium_vertex);
  conn->toward_light_end = from_light_side ? toward_from : toward_to;
  conn->toward_camera_end = from_light_side ? toward_to : toward_from;
  return tr;
}

void BdptIntegrator::TracePixel(int pixel, double x, double y, int64_t pass, Subpaths& paths,
                                PassImage& image, std::vector<Splat>& splats) const {
  Rng rng(settings_.seed, uint64_t(pass), uint64_t(pixel));
  const Ray ray = scene_.camera.GenerateRay(x + rng.Uniform(), y + rng.Uniform());
  Rng light_rng(settings_.seed, uint64_t(pass), kLightStreamBit | uint64_t(pixel));
  const int num_camera = CameraSubpath(ray, rng, paths.camera);
  const int num_light = LightSubpath(light_rng, paths.light);
  auto& cam = paths.camera;
  auto& lig = paths.light;
  const double paths_per_pass = double(settings_.layout.num_pixels());

  for (int t = 1; t <= num_camera; ++t) {
    for (int s = 0; s <= num_light; ++s) {
      const int depth = s + t - 2;
      if ((s == 0 && t == 1) || depth < 0 || depth > max_depth_) continue;
      if ((only_s_ >= 0 && s != only_s_) || (only_t_ >= 0 && t != only_t_)) continue;
      RGB value;
      int order = 0;
      Vertex sampled;
      ConnectionDensities conn;  // free-flight densities over the connection (none for s = 0)
      if (s == 0) {
        // The camera subpath reached an emitter.
        const Vertex& pt = cam[size_t(t - 1)];
        if (pt.type != Vertex::Type::kSurface) continue;
        const Shape& shape = scene_.shapes[size_t(pt.shape)];
        if (shape.emission.IsBlack()) continue;
        value = pt.beta * AreaLightEmitted(shape, pt.n, Normalize(cam[size_t(t - 2)].p - pt.p));
        order = pt.order;
      } else if (t == 1) {
        // Light tracing: connect the light vertex to the camera, splat.
        const Vertex& qs = lig[size_t(s - 1)];
        if (qs.delta || (s == 1 && qs.delta_light)) continue;
        Camera::Connection c;
        if (!scene_.camera.Connect(qs.p, &c)) continue;
        RGB f;
        if (s == 1) {
          const double cos_l = Dot(c.wi, qs.n);
          if (cos_l <= 0) continue;
          f = scene_.shapes[size_t(scene_.lights[size_t(qs.light)].shape)].emission * (cos_l / qs.pdf_fwd);
        } else {
          f = qs.beta * Scatter(qs, lig[size_t(s - 2)], c.wi) *
              (qs.oriented() ? std::abs(Dot(c.wi, qs.n)) : 1.0);
        }
        if (f.IsBlack()) continue;
        const Vec3 origin = qs.oriented() ? OffsetRayOrigin(qs.p, qs.n, c.wi) : qs.p;
        const RGB tr = ConnectionTransmittance(Ray{origin, c.wi, c.distance}, qs.stack,
                                               qs.type == Vertex::Type::kMedium, false, &conn, true);
        if (tr.IsBlack()) continue;
        value = f * tr * (c.importance / paths_per_pass);
        order = qs.order;
        sampled = cam[0];
        if (!OrderInRange(order)) continue;
        const RGB v = value * Weight(lig, cam, &sampled, s, t, conn);
        splats.push_back({c.pixel, order, v});  // non-finite ones are counted when added
        continue;
      } else if (s == 1) {
        // Next-event estimation from the camera vertex.
        const Vertex& pt = cam[size_t(t - 1)];
        if (pt.delta || scene_.lights.empty()) continue;
        const int li = int(rng.UniformInt(uint32_t(scene_.lights.size())));
        const Light& light = scene_.lights[size_t(li)];
        LightSample ls;
        if (!SampleLight(light, scene_.shapes, pt.p, {rng.Uniform(), rng.Uniform()}, &ls)) continue;
        const RGB f =
            Scatter(pt, cam[size_t(t - 2)], ls.wi) * (pt.oriented() ? std::abs(Dot(ls.wi, pt.n)) : 1.0);
        if (f.IsBlack()) continue;
        const Vec3 origin = pt.oriented() ? OffsetRayOrigin(pt.p, pt.n, ls.wi) : pt.p;
        const Ray shadow =
            ls.delta ? Ray{origin, ls.wi, ls.distance} : ShadowRayBetween(pt.p, pt.n, ls.p, ls.n);
        const RGB tr =
            ConnectionTransmittance(shadow, pt.stack, pt.type == Vertex::Type::kMedium, false, &conn, false);
        if (tr.IsBlack()) continue;
        value = pt.beta * f * tr * ls.radiance / (ls.pdf * light_select_pdf_);
        order = pt.order;
        sampled.type = Vertex::Type::kLight;
        sampled.p = ls.p;
        sampled.light = li;
        sampled.delta_light = light.IsDelta();
        if (light.type == LightType::kArea) {
          const Shape& shape = scene_.shapes[size_t(light.shape)];
          sampled.n = shape.emit_front ? ls.n : -ls.n;
          sampled.pdf_fwd = light_select_pdf_ / light.area;
        } else {
          sampled.pdf_fwd = light_select_pdf_;
        }
      } else {
        // Connect a light vertex and a camera vertex.
        const Vertex& qs = lig[size_t(s - 1)];
        const Vertex& pt = cam[size_t(t - 1)];
        if (qs.delta || pt.delta) continue;
        const Vec3 d = pt.p - qs.p;
        const double dist = Length(d);
        if (dist == 0) continue;
        const Vec3 w = d / dist;  // from the light side toward the camera side
        const RGB fl = Scatter(qs, lig[size_t(s - 2)], w) * (qs.oriented() ? std::abs(Dot(w, qs.n)) : 1.0);
        const RGB fc = Scatter(pt, cam[size_t(t - 2)], -w) * (pt.oriented() ? std::abs(Dot(w, pt.n)) : 1.0);
        if (fl.IsBlack() || fc.IsBlack()) continue;
        const Ray shadow = ShadowRayBetween(qs.p, qs.n, pt.p, pt.n);
        const RGB tr = ConnectionTransmittance(shadow, qs.stack, qs.type == Vertex::Type::kMedium,
                                               pt.type == Vertex::Type::kMedium, &conn, true);
        if (tr.IsBlack()) continue;
        value = qs.beta * fl * tr * fc * pt.beta / (dist * dist);
        order = qs.order + pt.order;
      }
      if (!OrderInRange(order) || value.IsBlack()) continue;
      const RGB v = value * Weight(lig, cam, &sampled, s, t, conn);
      image.AddContribution(pixel, order, v);
    }
  }
}

}  // namespace haze
