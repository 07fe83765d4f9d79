// upbp: unified points, beams and paths (Krivanek, Georgiev, Hachisuka,
// Vevoda, Sik, Nowrouzezahrai, Jarosz 2014), for media behind and inside
// smooth dielectrics, lit by point, spot and area lights.
//
// Per pass: a light pass traces light_paths light subpaths (the sampler
// shared with bdpt) and keeps their vertices and medium pieces; then every
// pixel traces one camera subpath and combines, under one extended MIS
// (upbp_mis.h), the estimators that are on:
//   bpt   bidirectional connections: s = 0 (emitters hit), s = 1 (next-event
//         estimation), s, t >= 2 against the light path of the pixel's index
//         (modulo light_paths), and t = 1 (every light path to the camera,
//         splatted in the light pass, added in FinishPass in path order);
//   surf  surface photon mapping at diffuse camera vertices (radius_surf);
//   pp3d  photon points x query points at camera medium vertices (3D kernel);
//   pb2d  photon points x query beams: the camera's medium pieces gather the
//         photon points within radius_pb2d of them (2D kernel). Of the two
//         point-beam variants this is the one UPBP uses; photon beams x query
//         points are not implemented;
//   bb1d  photon beams x query beams: the medium pieces of the first
//         beam_paths light paths against the camera's pieces (1D kernel,
//         divided by sin theta between the beams).
// The kernels are constant over their support (a ball, disk or interval).
// Photon points are light vertices after the light (medium vertices, and
// diffuse surface vertices for surf); photon beams are pieces of light paths
// inside a medium, short (to the sampled event) or long (to the piece's end:
// the transmittance is then part of the estimate); query beams likewise.
//
// Radii are fractions of the scene's bounding radius (radius_relative) or
// absolute, and shrink per pass (global pass index k) as r_k = r_0 (k +
// 1)^((alpha - 1) / d), d the kernel's dimension (Knaus and Zwicker 2011): with
// alpha < 1 every estimator is consistent.
//
// Parameters (besides min_order / max_order):
//   max_depth (int, 32), rr_depth (int, 8)   as bdpt
//   bpt, surf, pp3d, pb2d, bb1d (bool, true)  which estimators run
//   mis (power | balance | none)              heuristic (none: equal weights)
//   radius (0.01), radius_surf, radius_pp3d, radius_pb2d, radius_bb1d (0: radius)
//   radius_relative (bool, true), radius_alpha (real, 0.75)
//   light_paths (int, 0: one per pixel), beam_paths (int, 0: light_paths / 8)
//   photon_beams (short | long, short), query_beams (short | long, long)
//   debug_layers (bool, true)  the share of each estimator after MIS in
//                              layers upbp.bpt, upbp.surf, ...
//   mis_prefix (bool, true)    debug: false sums every MIS denominator over
//                              the whole path per estimate (slower, same weights)
// MIS evaluates every technique's densities on the same path: a merged
// vertex is the photon's position (the camera's density is taken there, not
// at its own nearby vertex), or the weights of merges at different vertices
// stop summing to 1 where 1/d^2 varies within the radius. The denominators'
// terms deep inside a subpath are summed once per subpath (MisPrefix), so an
// estimate's weight costs O(1), not O(path length).
// Deterministic: every random number comes from (seed, pass, path or
// pixel) streams, the light pass fills chunks in parallel and concatenates
// them in order, and the search structures are built from that order.
#include "integrators/upbp/upbp.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "integrators/common/path_params.h"

namespace haze {

namespace {
constexpr uint64_t kLightStreamBit = uint64_t(1) << 62;
constexpr int kPathsPerChunk = 256;
constexpr int kMaxChunksPerBeam = 16;

SubpathSampler::Options SamplerOptions(const RenderSettings& settings, const IntegratorParams& params,
                                       bool tables) {
  SubpathSampler::Options o;
  o.max_depth = params.Int("max_depth");
  o.rr_depth = params.Int("rr_depth");
  o.max_order = settings.max_order;
  // upbp_ms: subpaths need no order beyond m - 1 (the tables carry the rest).
  if (tables && o.max_order < 0) o.max_order = params.Int("ms_order") - 1;
  o.short_photon_beams = params.Choice("photon_beams") == "short";
  o.short_query_beams = params.Choice("query_beams") == "short";
  return o;
}

void RaiseTo(std::atomic<uint64_t>& peak, uint64_t value) {
  uint64_t seen = peak.load();
  while (value > seen && !peak.compare_exchange_weak(seen, value)) {
  }
}

template <typename T>
size_t Bytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}
}  // namespace

std::vector<ParamSpec> UpbpIntegrator::Params() {
  using T = ParamSpec::Type;
  std::vector<ParamSpec> params = PathLengthParams();
  params[0].default_value = std::string("32");
  params[0].lo = 0;
  params[0].doc = std::string("maximum scattering events (surface + volume) of a full path");
  params[1].default_value = std::string("8");
  params.push_back({"bpt", T::kBool, "true", 0, 0, {}, "bidirectional connections (and light tracing)"});
  params.push_back({"surf", T::kBool, "true", 0, 0, {}, "surface photon mapping"});
  params.push_back({"pp3d", T::kBool, "true", 0, 0, {}, "photon points x query points (3D kernel)"});
  params.push_back({"pb2d", T::kBool, "true", 0, 0, {}, "photon points x query beams (2D kernel)"});
  params.push_back({"bb1d", T::kBool, "true", 0, 0, {}, "photon beams x query beams (1D kernel)"});
  params.push_back({"mis",
                    T::kChoice,
                    "power",
                    0,
                    0,
                    {"power", "balance", "none"},
                    "MIS heuristic over all techniques (none: equal weights)"});
  params.push_back(
      {"radius", T::kReal, "0.01", 1e-9, 1e9, {}, "kernel radius of every estimator without its own"});
  for (const char* e : {"surf", "pp3d", "pb2d", "bb1d"})
    params.push_back(
        {std::string("radius_") + e, T::kReal, "0", 0, 1e9, {}, std::string(e) + " radius (0: radius)"});
  params.push_back(
      {"radius_relative", T::kBool, "true", 0, 0, {}, "radii are fractions of the scene's bounding radius"});
  params.push_back({"radius_alpha",
                    T::kReal,
                    "0.75",
                    0.01,
                    1,
                    {},
                    "progressive radius reduction: r_k = r_0 (k+1)^((alpha-1)/dim); 1: fixed radii"});
  params.push_back({"light_paths", T::kInt, "0", 0, 1e8, {}, "light paths per pass (0: one per pixel)"});
  params.push_back({"beam_paths",
                    T::kInt,
                    "0",
                    0,
                    1e8,
                    {},
                    "light paths whose beams bb1d uses (0: light_paths / 8, at least 1)"});
  params.push_back({"photon_beams", T::kChoice, "short", 0, 0, {"short", "long"}, "photon beam length"});
  params.push_back({"query_beams", T::kChoice, "long", 0, 0, {"short", "long"}, "query beam length"});
  params.push_back({"debug_layers", T::kBool, "true", 0, 0, {}, "per-estimator layers upbp.<estimator>"});
  params.push_back(
      {"mis_prefix",
       T::kBool,
       "true",
       0,
       0,
       {},
       "debug: MIS denominators from per-subpath prefix sums (false: the full walk per estimate)"});
  return params;
}

std::vector<std::string> UpbpIntegrator::DebugLayers() {
  std::vector<std::string> names;
  for (upbp::Estimator e : {upbp::kBpt, upbp::kSurf, upbp::kPp3d, upbp::kPb2d, upbp::kBb1d})
    names.push_back(std::string("upbp.") + upbp::EstimatorName(e));
  return names;
}

UpbpIntegrator::UpbpIntegrator(const Scene& scene, const RenderSettings& settings,
                               const IntegratorParams& params, bool tables)
    : Integrator(scene, settings),
      max_depth_(params.Int("max_depth")),
      radius_alpha_(params.Real("radius_alpha")),
      short_photon_beams_(params.Choice("photon_beams") == "short"),
      short_query_beams_(params.Choice("query_beams") == "short"),
      debug_layers_(params.Bool("debug_layers")),
      mis_prefix_(params.Bool("mis_prefix")),
      scene_radius_(scene.BoundingRadius()),
      sampler_(scene, SamplerOptions(settings, params, tables)) {
  if (scene.camera.type != Camera::Type::kPerspective)
    throw std::invalid_argument("upbp: only perspective cameras are supported (scene " + scene.file + ")");
  for (const Light& light : scene.lights)
    if (light.type == LightType::kDirectional)
      throw std::invalid_argument("upbp: directional lights are not supported (scene " + scene.file + ")");
  estimators_ = (params.Bool("bpt") ? upbp::kBpt : 0u) | (params.Bool("surf") ? upbp::kSurf : 0u) |
                (params.Bool("pp3d") ? upbp::kPp3d : 0u) | (params.Bool("pb2d") ? upbp::kPb2d : 0u) |
                (params.Bool("bb1d") ? upbp::kBb1d : 0u);
  if (!estimators_) throw std::invalid_argument("upbp: every estimator is off (bpt, surf, pp3d, pb2d, bb1d)");
  const std::string& mis = params.Choice("mis");
  mis_exponent_ = mis == "power" ? 2 : (mis == "balance" ? 1 : 0);
  const double scale = params.Bool("radius_relative") ? scene_radius_ : 1.0;
  auto radius = [&](const char* name) {
    const double r = params.Real(name);
    return (r > 0 ? r : params.Real("radius")) * scale;
  };
  radius_surf_ = radius("radius_surf");
  radius_pp3d_ = radius("radius_pp3d");
  radius_pb2d_ = radius("radius_pb2d");
  radius_bb1d_ = radius("radius_bb1d");
  light_paths_ = params.Int("light_paths") > 0 ? params.Int("light_paths") : settings.layout.num_pixels();
  beam_paths_ = params.Int("beam_paths") > 0 ? std::min(params.Int("beam_paths"), light_paths_)
                                             : std::max(1, light_paths_ / 8);
  if (tables) SetUpTables(params);
}

std::unique_ptr<PassState> UpbpIntegrator::CreatePassState() const {
  auto state = std::make_unique<UpbpPassState>();
  state->chunks.resize(size_t((light_paths_ + kPathsPerChunk - 1) / kPathsPerChunk));
  return state;
}

void UpbpIntegrator::TraceLightChunk(int64_t pass, int chunk, UpbpPassState& s) const {
  UpbpPassState::Chunk& c = s.chunks[size_t(chunk)];
  c.vertices.clear();
  c.prefix.clear();
  c.path_begin.clear();
  c.pieces.clear();
  c.piece_path.clear();
  c.splats.clear();
  c.ms_sources.clear();
  std::vector<Vertex> path;
  std::vector<WalkPiece> pieces;
  const bool want_pieces = estimators_ & upbp::kBb1d;
  MisScratch mis;
  std::vector<double> prefix;
  const int begin = chunk * kPathsPerChunk, end = std::min(light_paths_, begin + kPathsPerChunk);
  for (int p = begin; p < end; ++p) {
    Rng rng(settings_.seed, uint64_t(pass), kLightStreamBit | uint64_t(p));
    pieces.clear();
    const int n = sampler_.LightSubpath(rng, path, want_pieces && p < beam_paths_ ? &pieces : nullptr);
    c.path_begin.push_back(uint32_t(c.vertices.size()));
    c.vertices.insert(c.vertices.end(), path.begin(), path.begin() + n);
    if (mis_prefix_) {
      PrefixSums(path.data(), n, true, s.mis, mis, prefix);
      c.prefix.insert(c.prefix.end(), prefix.begin(), prefix.end());
    }
    for (const WalkPiece& w : pieces) {
      c.pieces.push_back(w);
      c.piece_path.push_back(uint32_t(p));
    }
    if (estimators_ & upbp::kBpt)
      LightTrace(s.mis, path.data(), n, mis_prefix_ ? prefix.data() : nullptr, c.splats, mis);
    if (ms_on_) AddMsSource(path.data(), n, c);
  }
}

void UpbpIntegrator::LightPass(int64_t pass, PassState* state) const {
  auto& s = *static_cast<UpbpPassState*>(state);
  // This pass's radii: r_k = r_0 (k + 1)^((alpha - 1) / dim).
  const double k1 = double(pass + 1);
  s.r_surf = radius_surf_ * std::pow(k1, (radius_alpha_ - 1) / 2);
  s.r_pp3d = radius_pp3d_ * std::pow(k1, (radius_alpha_ - 1) / 3);
  s.r_pb2d = radius_pb2d_ * std::pow(k1, (radius_alpha_ - 1) / 2);
  s.r_bb1d = radius_bb1d_ * std::pow(k1, radius_alpha_ - 1);
  upbp::MisSettings& mis = s.mis;
  mis.estimators = estimators_;
  mis.exponent = mis_exponent_;
  const double nl = double(light_paths_), nb = double(beam_paths_);
  mis.light_tracing_count = nl / double(settings_.layout.num_pixels());
  mis.surf_factor = nl * kPi * s.r_surf * s.r_surf;
  mis.pp3d_factor = nl * (4.0 / 3.0) * kPi * s.r_pp3d * s.r_pp3d * s.r_pp3d;
  mis.pb2d_factor = nl * kPi * s.r_pb2d * s.r_pb2d;
  mis.bb1d_factor = nb * 2 * s.r_bb1d;

  tbb::parallel_for(tbb::blocked_range<size_t>(0, s.chunks.size(), 1),
                    [&](const tbb::blocked_range<size_t>& r) {
                      for (size_t c = r.begin(); c < r.end(); ++c) TraceLightChunk(pass, int(c), s);
                    });
  s.vertices.clear();
  s.light_prefix.clear();
  s.path_begin.clear();
  s.vertex_path.clear();
  s.beams.clear();
  s.beam_path.clear();
  s.ms_sources.resize(scene_.media.size());
  for (auto& sources : s.ms_sources) sources.clear();
  for (const auto& c : s.chunks) {
    for (const MsSource& source : c.ms_sources) s.ms_sources[size_t(source.medium)].push_back(source);
    const uint32_t offset = uint32_t(s.vertices.size());
    for (size_t k = 0; k < c.path_begin.size(); ++k) {
      s.path_begin.push_back(offset + c.path_begin[k]);
      const uint32_t next = k + 1 < c.path_begin.size() ? c.path_begin[k + 1] : uint32_t(c.vertices.size());
      s.vertex_path.insert(s.vertex_path.end(), next - c.path_begin[k], uint32_t(s.path_begin.size() - 1));
    }
    s.vertices.insert(s.vertices.end(), c.vertices.begin(), c.vertices.end());
    s.light_prefix.insert(s.light_prefix.end(), c.prefix.begin(), c.prefix.end());
    s.beams.insert(s.beams.end(), c.pieces.begin(), c.pieces.end());
    s.beam_path.insert(s.beam_path.end(), c.piece_path.begin(), c.piece_path.end());
  }
  s.path_begin.push_back(uint32_t(s.vertices.size()));
  BuildSearchStructures(s);
}

void UpbpIntegrator::BuildSearchStructures(UpbpPassState& s) const {
  s.medium_photons.clear();
  s.surface_photons.clear();
  s.medium_positions.clear();
  s.surface_positions.clear();
  const bool medium_points = estimators_ & (upbp::kPp3d | upbp::kPb2d);
  const bool surface_points = estimators_ & upbp::kSurf;
  for (size_t path = 0; path + 1 < s.path_begin.size(); ++path) {
    // Vertex 0 is on the light: merging there is no technique.
    for (uint32_t v = s.path_begin[path] + 1; v < s.path_begin[path + 1]; ++v) {
      const Vertex& x = s.vertices[v];
      if (x.is_medium() && medium_points) {
        s.medium_photons.push_back(v);
        s.medium_positions.push_back(x.p);
      } else if (x.type == Vertex::Type::kSurface && !x.delta && surface_points) {
        s.surface_photons.push_back(v);
        s.surface_positions.push_back(x.p);
      }
    }
  }
  if (estimators_ & upbp::kPp3d)
    s.medium_grid.Build(s.medium_positions.data(), s.medium_positions.size(), s.r_pp3d);
  if (surface_points) s.surface_grid.Build(s.surface_positions.data(), s.surface_positions.size(), s.r_surf);
  if (estimators_ & upbp::kPb2d) {
    std::vector<Bounds3> boxes(s.medium_positions.size());
    const Vec3 r(s.r_pb2d, s.r_pb2d, s.r_pb2d);
    for (size_t i = 0; i < boxes.size(); ++i)
      boxes[i] = {s.medium_positions[i] - r, s.medium_positions[i] + r};
    s.photon_bvh.Build(boxes.data(), boxes.size());
  }
  s.beam_chunks.clear();
  if (estimators_ & upbp::kBb1d) {
    // Long beams through a medium without walls are cut at the scene's diameter.
    const double max_length = 2 * scene_radius_;
    std::vector<Bounds3> boxes;
    const Vec3 r(s.r_bb1d, s.r_bb1d, s.r_bb1d);
    for (size_t b = 0; b < s.beams.size(); ++b) {
      const WalkPiece& w = s.beams[b];
      const double length =
          std::min(short_photon_beams_ ? std::min(w.t_event, w.t_end) : w.t_end, max_length);
      if (!(length > 0)) continue;
      // Pieces of at most ~8 radii keep the boxes of oblique beams tight.
      const int pieces = std::clamp(int(std::ceil(length / (8 * s.r_bb1d))), 1, kMaxChunksPerBeam);
      for (int k = 0; k < pieces; ++k) {
        const double t0 = length * k / pieces, t1 = length * (k + 1) / pieces;
        Bounds3 box;
        box.Extend(w.o + w.d * t0 - r);
        box.Extend(w.o + w.d * t0 + r);
        box.Extend(w.o + w.d * t1 - r);
        box.Extend(w.o + w.d * t1 + r);
        boxes.push_back(box);
        s.beam_chunks.push_back({uint32_t(b), float(t0), float(k + 1 == pieces ? length : t1)});
      }
    }
    s.beam_bvh.Build(boxes.data(), boxes.size());
  }
  s.memory_bytes = Bytes(s.vertices) + Bytes(s.light_prefix) + Bytes(s.path_begin) + Bytes(s.vertex_path) +
                   Bytes(s.beams) + Bytes(s.beam_path) + Bytes(s.medium_photons) + Bytes(s.surface_photons) +
                   Bytes(s.medium_positions) + Bytes(s.surface_positions) + Bytes(s.beam_chunks) +
                   s.medium_grid.MemoryBytes() + s.surface_grid.MemoryBytes() + s.photon_bvh.MemoryBytes() +
                   s.beam_bvh.MemoryBytes();
  size_t ms_sources = 0;
  for (const auto& sources : s.ms_sources) {
    s.memory_bytes += Bytes(sources);
    ms_sources += sources.size();
  }
  for (const auto& c : s.chunks)
    s.memory_bytes += Bytes(c.vertices) + Bytes(c.prefix) + Bytes(c.path_begin) + Bytes(c.pieces) +
                      Bytes(c.piece_path) + Bytes(c.splats) + Bytes(c.ms_sources);
  RaiseTo(peak_bytes_, s.memory_bytes);
  RaiseTo(peak_photons_, s.medium_photons.size() + s.surface_photons.size());
  RaiseTo(peak_beams_, s.beam_chunks.empty() ? 0 : s.beams.size());
  RaiseTo(peak_ms_sources_, ms_sources);
}

nlohmann::json UpbpIntegrator::Stats() const {
  nlohmann::json stats = {{"peak_pass_bytes", peak_bytes_.load()},
                          {"peak_photon_points", peak_photons_.load()},
                          {"peak_photon_beams", peak_beams_.load()},
                          {"light_paths", light_paths_},
                          {"beam_paths", beam_paths_}};
  if (tables_) stats["peak_ms_sources"] = peak_ms_sources_.load();
  return stats;
}

void UpbpIntegrator::FinishPass(int64_t, PassState* state, PassImage& image) const {
  for (const auto& c : static_cast<UpbpPassState*>(state)->chunks)
    for (const auto& splat : c.splats) Add(image, splat.pixel, splat.order, splat.value, upbp::kBpt);
}

void UpbpIntegrator::Add(PassImage& image, int pixel, int order, const RGB& value, upbp::Estimator e) const {
  image.AddContribution(pixel, order, value, debug_layers_ ? upbp::EstimatorIndex(e) : -1);
}

const PathVertex* UpbpIntegrator::LightPath(const UpbpPassState& s, uint32_t path, int* count) const {
  const uint32_t b = s.path_begin[path], e = s.path_begin[path + 1];
  if (count) *count = int(e - b);
  return s.vertices.data() + b;
}

}  // namespace haze
