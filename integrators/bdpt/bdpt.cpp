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

}  // namespace

struct BdptIntegrator::Subpaths {
  std::vector<Vertex> camera, light;
  // MIS prefix sums (see PrefixSums), per vertex of either subpath.
  std::vector<double> camera_prefix, light_prefix;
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
  params.push_back({"mis_prefix",
                    T::kBool,
                    "true",
                    0,
                    0,
                    {},
                    "debug: MIS sums from per-subpath prefix sums (false: the full walk per connection)"});
  return params;
}

namespace {
SubpathSampler::Options SamplerOptions(const RenderSettings& settings, const IntegratorParams& params) {
  SubpathSampler::Options o;
  o.max_depth = params.Int("max_depth");
  o.rr_depth = params.Int("rr_depth");
  o.max_order = settings.max_order;
  return o;
}
}  // namespace

BdptIntegrator::BdptIntegrator(const Scene& scene, const RenderSettings& settings,
                               const IntegratorParams& params)
    : Integrator(scene, settings),
      max_depth_(params.Int("max_depth")),
      only_s_(params.Int("strategy_s")),
      only_t_(params.Int("strategy_t")),
      mis_prefix_(params.Bool("mis_prefix")),
      sampler_(scene, SamplerOptions(settings, params)) {
  const std::string& mis = params.Choice("mis");
  mis_ = mis == "power" ? Mis::kPower : (mis == "balance" ? Mis::kBalance : Mis::kNone);
  if (scene.camera.type != Camera::Type::kPerspective)
    throw std::invalid_argument("bdpt: only perspective cameras are supported (scene " + scene.file + ")");
  for (const Light& light : scene.lights)
    if (light.type == LightType::kDirectional)
      throw std::invalid_argument("bdpt: directional lights are not supported (scene " + scene.file + ")");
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

void BdptIntegrator::PrefixSums(const std::vector<Vertex>& path, bool light_side,
                                std::vector<double>& out) const {
  // P_i = r_i (P_{i-1} + [strategy i valid]), r_i = pdf_rev / pdf_fwd at
  // vertex i remapped: the ratio walk's sum over the strategies that split
  // the path at vertices <= i of this subpath, relative to the ratio at i + 1.
  out.resize(path.size());
  double sum = 0;
  for (size_t i = 0; i < path.size(); ++i) {
    const Vertex& v = path[i];
    const bool delta_before = i > 0 ? path[i - 1].delta : (light_side && v.delta_light);
    const bool valid = light_side ? !v.delta && !delta_before : i > 0 && !v.delta && !delta_before;
    sum = Ratio(v.pdf_rev, v.pdf_fwd) * (sum + (valid ? 1.0 : 0.0));
    out[i] = sum;
  }
}

double BdptIntegrator::Ratio(double pdf_rev, double pdf_fwd) const {
  if (mis_ == Mis::kNone) return 1;
  const double rev = pdf_rev != 0 ? pdf_rev : 1.0, fwd = pdf_fwd != 0 ? pdf_fwd : 1.0;
  return mis_ == Mis::kPower ? (rev * rev) / (fwd * fwd) : rev / fwd;
}

double BdptIntegrator::MisWeight(const Subpaths& paths, const Vertex* sampled, int s, int t,
                                 const ConnectionDensities& conn) const {
  const std::vector<Vertex>& light = paths.light;
  const std::vector<Vertex>& camera = paths.camera;
  if (s + t == 2) return 1;  // s = 0 only: TracePixel skips s = t = 1
  // The connection's end vertices; the strategy's sampled endpoint stands
  // for the subpath's own at s = 1 (next-event estimation) and t = 1.
  const Vertex* qs = s == 1 ? sampled : (s > 1 ? &light[size_t(s - 1)] : nullptr);
  const Vertex* pt = t == 1 ? sampled : &camera[size_t(t - 1)];
  const Vertex* qs_minus = s > 1 ? &light[size_t(s - 2)] : nullptr;
  const Vertex* pt_minus = t > 1 ? &camera[size_t(t - 2)] : nullptr;
  auto light_at = [&](int i) -> const Vertex& { return i == s - 1 ? *qs : light[size_t(i)]; };
  auto camera_at = [&](int i) -> const Vertex& { return i == t - 1 ? *pt : camera[size_t(i)]; };

  // Densities of the connection vertices as the other side would sample them.
  const double pt_rev =
      s > 0 ? sampler_.Pdf(*qs, qs_minus, *pt) * conn.toward_camera_end : sampler_.LightOriginPdf(*pt);
  double pt_minus_rev = 0;
  if (pt_minus) {
    if (s > 0) {
      pt_minus_rev = sampler_.Pdf(*pt, qs, *pt_minus) * pt_minus->flight_rev;
    } else {  // pt is on an emitter: its emission density toward pt_minus
      pt_minus_rev = SubpathSampler::ConvertDensity(
                         sampler_.EmissionPdfDir(*pt, Normalize(pt_minus->p - pt->p)), *pt, *pt_minus) *
                     pt_minus->flight_rev;
    }
  }
  const double qs_rev = qs ? sampler_.Pdf(*pt, pt_minus, *qs) * conn.toward_light_end : 0;
  const double qs_minus_rev = qs_minus ? sampler_.Pdf(*qs, pt, *qs_minus) * qs_minus->flight_rev : 0;

  // The ratio walk (Veach 1997, sec. 10.2) outward from the connection;
  // beyond the two vertices next to it on either side the densities are the
  // subpath's own, and a prefix sum stands for the rest of the walk.
  double sum = 0, ri = 1;
  const int camera_stop = mis_prefix_ && t >= 3 ? t - 3 : 0;
  for (int i = t - 1; i > camera_stop; --i) {
    const Vertex& v = camera_at(i);
    ri *= Ratio(i == t - 1 ? pt_rev : (i == t - 2 ? pt_minus_rev : v.pdf_rev), v.pdf_fwd);
    if (!v.delta && !camera_at(i - 1).delta) sum += ri;
  }
  if (camera_stop > 0) sum += ri * paths.camera_prefix[size_t(camera_stop)];
  ri = 1;
  const int light_stop = mis_prefix_ && s >= 3 ? s - 3 : -1;
  for (int i = s - 1; i > light_stop; --i) {
    const Vertex& v = light_at(i);
    ri *= Ratio(i == s - 1 ? qs_rev : (i == s - 2 ? qs_minus_rev : v.pdf_rev), v.pdf_fwd);
    const bool delta_before = i > 0 ? light_at(i - 1).delta : v.delta_light;
    if (!v.delta && !delta_before) sum += ri;
  }
  if (light_stop >= 0) sum += ri * paths.light_prefix[size_t(light_stop)];
  return 1.0 / (1.0 + sum);
}

double BdptIntegrator::Weight(const Subpaths& paths, const Vertex* sampled, int s, int t,
                              const ConnectionDensities& conn) const {
  // A strategy chosen on its own is an unbiased estimator of its path class.
  if (only_s_ >= 0 || only_t_ >= 0) return 1;
  return MisWeight(paths, sampled, s, t, conn);
}

void BdptIntegrator::TracePixel(int pixel, double x, double y, int64_t pass, Subpaths& paths,
                                PassImage& image, std::vector<Splat>& splats) const {
  Rng rng(settings_.seed, uint64_t(pass), uint64_t(pixel));
  const Ray ray = scene_.camera.GenerateRay(x + rng.Uniform(), y + rng.Uniform());
  Rng light_rng(settings_.seed, uint64_t(pass), kLightStreamBit | uint64_t(pixel));
  const int num_camera = sampler_.CameraSubpath(ray, rng, paths.camera);
  const int num_light = sampler_.LightSubpath(light_rng, paths.light);
  auto& cam = paths.camera;
  auto& lig = paths.light;
  if (mis_prefix_) {
    PrefixSums(cam, false, paths.camera_prefix);
    PrefixSums(lig, true, paths.light_prefix);
  }
  const double paths_per_pass = double(settings_.layout.num_pixels());

  for (int t = 1; t <= num_camera; ++t) {
    for (int s = 0; s <= num_light; ++s) {
      const int depth = s + t - 2;
      if ((s == 0 && t == 1) || depth < 0 || depth > max_depth_) continue;
      if ((only_s_ >= 0 && s != only_s_) || (only_t_ >= 0 && t != only_t_)) continue;
      // An emitter seen directly (s + t = 2) comes from s = 0 alone, weight 1
      // (MisWeight): its light-tracing twin s = t = 1 would count it twice.
      if (s == 1 && t == 1 && only_s_ < 0 && only_t_ < 0) continue;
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
        Camera::Connection c;
        value = sampler_.CameraConnection(lig.data(), s, &c, &conn) / paths_per_pass;
        if (value.IsBlack()) continue;
        order = qs.order;
        sampled = cam[0];
        if (!OrderInRange(order)) continue;
        const RGB v = value * Weight(paths, &sampled, s, t, conn);
        splats.push_back({c.pixel, order, v});  // non-finite ones are counted when added
        continue;
      } else if (s == 1) {
        // Next-event estimation from the camera vertex.
        const Vertex& pt = cam[size_t(t - 1)];
        if (pt.delta) continue;
        value = sampler_.NextEvent(pt, cam[size_t(t - 2)], rng, &sampled, &conn);
        if (value.IsBlack()) continue;
        order = pt.order;
      } else {
        // Connect a light vertex and a camera vertex.
        const Vertex& qs = lig[size_t(s - 1)];
        const Vertex& pt = cam[size_t(t - 1)];
        if (qs.delta || pt.delta) continue;
        const Vec3 d = pt.p - qs.p;
        const double dist = Length(d);
        if (dist == 0) continue;
        const Vec3 w = d / dist;  // from the light side toward the camera side
        const RGB fl =
            sampler_.Scatter(qs, lig[size_t(s - 2)], w) * (qs.oriented() ? std::abs(Dot(w, qs.n)) : 1.0);
        const RGB fc =
            sampler_.Scatter(pt, cam[size_t(t - 2)], -w) * (pt.oriented() ? std::abs(Dot(w, pt.n)) : 1.0);
        if (fl.IsBlack() || fc.IsBlack()) continue;
        const Ray shadow = ShadowRayBetween(qs.p, qs.n, pt.p, pt.n);
        const RGB tr = sampler_.ConnectionTransmittance(shadow, qs.stack, qs.type == Vertex::Type::kMedium,
                                                        pt.type == Vertex::Type::kMedium, &conn, true);
        if (tr.IsBlack()) continue;
        value = qs.beta * fl * tr * fc * pt.beta / (dist * dist);
        order = qs.order + pt.order;
      }
      if (!OrderInRange(order) || value.IsBlack()) continue;
      const RGB v = value * Weight(paths, &sampled, s, t, conn);
      image.AddContribution(pixel, order, v);
    }
  }
}

}  // namespace haze
