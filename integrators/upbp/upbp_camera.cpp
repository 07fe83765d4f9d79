// upbp's estimates: bidirectional connections, light tracing and the
// merging estimators, each weighted by the extended MIS over the full path
// it found (assembled here from the two subpaths and the junction's own
// densities; upbp_mis.h defines the techniques).
#include <algorithm>
#include <cmath>

#include "integrators/upbp/upbp.h"

namespace haze {

namespace {
using upbp::MisVertex;

// A subpath vertex as MIS sees it: a light vertex's forward densities are
// the light side's, a camera vertex's the camera side's.
MisVertex ToMisVertex(const PathVertex& v, bool light_side, bool first_of_path) {
  MisVertex m;
  m.pl = light_side ? v.pdf_fwd : v.pdf_rev;
  m.pc = light_side ? v.pdf_rev : v.pdf_fwd;
  m.l_beam = light_side ? v.beam_ratio_fwd : v.beam_ratio_rev;
  m.c_beam = light_side ? v.beam_ratio_rev : v.beam_ratio_fwd;
  m.medium = v.is_medium();
  m.specular = v.delta;
  m.delta_light = first_of_path && v.delta_light;
  return m;
}

double SinBetween(const Vec3& a, const Vec3& b) { return Length(Cross(a, b)); }

// sin theta at x between the directions toward prev and next (BB1D's Jacobian).
double SinAt(const Vec3& prev, const Vec3& x, const Vec3& next) {
  const Vec3 a = x - prev, b = x - next;
  const double la = Length(a), lb = Length(b);
  return la > 0 && lb > 0 ? SinBetween(a / la, b / lb) : 0;
}

// Flight densities at distance t along a piece: forward (an event there),
// and back to the piece's start vertex, with their beam ratios.
struct PieceFlight {
  RGB tr;
  double event = 0, pass = 0;
  double fwd = 0, fwd_beam_ratio = 0, rev = 0, rev_beam_ratio = 0;
};
PieceFlight AtDistance(const WalkPiece& w, const Medium& m, double t, bool short_fwd, bool short_rev) {
  PieceFlight f;
  f.tr = m.Transmittance(t);
  f.event = FreeFlightDensity(m, f.tr, true);
  f.pass = FreeFlightDensity(m, f.tr, false);
  f.fwd = w.pass_before * f.event;
  f.fwd_beam_ratio = f.event > 0 ? (short_fwd ? f.pass : 1.0) / f.event : 0;
  if (w.first) {
    f.rev = w.start_medium ? f.event : f.pass;
    f.rev_beam_ratio = w.start_medium && f.event > 0 ? (short_rev ? f.pass : 1.0) / f.event : 0;
  } else {
    f.rev = f.pass * w.rev_before;
    f.rev_beam_ratio = w.start_beam_ratio;
  }
  return f;
}

RGB SafeDivide(const RGB& a, const RGB& b) {
  return RGB(b.r > 0 ? a.r / b.r : 0, b.g > 0 ? a.g / b.g : 0, b.b > 0 ? a.b / b.b : 0);
}

}  // namespace

void UpbpIntegrator::PrefixSums(const Vertex* v, int n, bool light_side, const upbp::MisSettings& settings,
                                MisScratch& m, std::vector<double>& out) {
  m.mis.resize(size_t(n));
  for (int j = 0; j < n; ++j) {
    m.mis[size_t(j)] = ToMisVertex(v[j], light_side, light_side && j == 0);
    if ((settings.estimators & upbp::kBb1d) && j >= 1 && j + 1 < n && v[j].is_medium())
      m.mis[size_t(j)].sin_theta = SinAt(v[j - 1].p, v[j].p, v[j + 1].p);
  }
  out.resize(size_t(n));
  if (light_side) {
    upbp::LightPrefixSums(m.mis.data(), n, settings, out.data());
  } else {
    upbp::CameraPrefixSums(m.mis.data(), n, settings, out.data());
  }
}

void UpbpIntegrator::AssemblePath(const Vertex* light, int nl, const double* light_sums, const Vertex* camera,
                                  int nc, const double* camera_sums, int gap, MisScratch& m) const {
  const int n = nl + gap + nc;
  // Entries outside the window keep whatever they held: MIS does not read them.
  m.mis.resize(size_t(n));
  m.pos.resize(size_t(n));
  // A prefix stands for every split up to the light side's third-last vertex
  // and from the camera side's on: the estimate's own densities are in the
  // last two vertices of either side (upbp_mis.h).
  m.prefix = {};
  const int light_cut = nl + gap - 2, camera_cut = nc - 2;
  if (light_sums && light_cut >= 0) m.prefix = {light_cut, light_sums[light_cut], 0, 0};
  if (camera_sums && camera_cut >= 1) {
    m.prefix.camera_cut = camera_cut;
    m.prefix.camera_sum = camera_sums[camera_cut - 1];
  }
  m.lo = std::max(m.prefix.light_cut, 0);
  m.hi = n - 1 - m.prefix.camera_cut;
  // Positions one further on each side: sin theta at the window's ends.
  const int pos_lo = std::max(m.lo - 1, 0), pos_hi = std::min(m.hi + 1, n - 1);
  for (int j = pos_lo; j < std::min(nl, pos_hi + 1); ++j) {
    if (j >= m.lo) m.mis[size_t(j)] = ToMisVertex(light[j], true, j == 0);
    m.pos[size_t(j)] = light[j].p;
  }
  for (int j = std::max(nl, m.lo); j < std::min(nl + gap, m.hi + 1); ++j) m.mis[size_t(j)] = MisVertex{};
  for (int j = std::max(nl + gap, pos_lo); j <= pos_hi; ++j) {
    const Vertex& v = camera[n - 1 - j];
    if (j <= m.hi) m.mis[size_t(j)] = ToMisVertex(v, false, false);
    m.pos[size_t(j)] = v.p;
  }
}

double UpbpIntegrator::Weight(MisScratch& m, upbp::Technique t, const upbp::MisSettings& settings) const {
  // sin theta between the light-side and camera-side directions at the window's medium vertices.
  const int n = int(m.mis.size());
  const int end = std::min(m.hi, n - 2);
  for (int j = std::max(m.lo, 1); (settings.estimators & upbp::kBb1d) && j <= end; ++j)
    if (m.mis[size_t(j)].medium)
      m.mis[size_t(j)].sin_theta = SinAt(m.pos[size_t(j - 1)], m.pos[size_t(j)], m.pos[size_t(j + 1)]);
  return upbp::MisWeight(m.mis.data(), n, t, settings, m.prefix);
}

void UpbpIntegrator::RenderTile(const Tile& tile, int64_t pass, const PassState* state,
                                PassImage& image) const {
  const auto& s = *static_cast<const UpbpPassState*>(state);
  CameraScratch scratch;
  scratch.camera.reserve(size_t(max_depth_ + 2));
  const int width = settings_.layout.width();
  for (int y = tile.y0; y < tile.y1; ++y)
    for (int x = tile.x0; x < tile.x1; ++x) TracePixel(y * width + x, x, y, pass, s, scratch, image);
}

void UpbpIntegrator::TracePixel(int pixel, double x, double y, int64_t pass, const UpbpPassState& s,
                                CameraScratch& scratch, PassImage& image) const {
  Rng rng(settings_.seed, uint64_t(pass), uint64_t(pixel));
  const Ray ray = scene_.camera.GenerateRay(x + rng.Uniform(), y + rng.Uniform());
  scratch.pieces.clear();
  const bool beams = estimators_ & (upbp::kPb2d | upbp::kBb1d);
  sampler_.CameraSubpath(ray, rng, scratch.camera, beams || ms_on_ ? &scratch.pieces : nullptr);
  if (mis_prefix_)
    PrefixSums(scratch.camera.data(), int(scratch.camera.size()), false, s.mis, scratch.mis,
               scratch.camera_prefix);
  if (estimators_ & upbp::kBpt) Connect(pixel, s, uint32_t(pixel % light_paths_), scratch, rng, image);
  if (estimators_ & (upbp::kSurf | upbp::kPp3d)) MergePoints(pixel, s, scratch, image);
  if (beams) MergeQueryBeams(pixel, s, scratch, image);
  // Last: its random numbers leave the order layers below m bitwise upbp's.
  if (ms_on_) GatherTables(pixel, s, scratch, rng, image);
}

void UpbpIntegrator::Connect(int pixel, const UpbpPassState& s, uint32_t light_path, CameraScratch& scratch,
                             Rng& rng, PassImage& image) const {
  const std::vector<Vertex>& cam = scratch.camera;
  int num_light = 0;
  const Vertex* lig = LightPath(s, light_path, &num_light);
  const double* light_sums = LightSums(s, lig);
  const double* camera_sums = CameraSums(scratch);
  const int num_camera = int(cam.size());
  MisScratch& m = scratch.mis;
  for (int t = 2; t <= num_camera; ++t) {
    const Vertex& pt = cam[size_t(t - 1)];
    const Vertex& pt_minus = cam[size_t(t - 2)];
    for (int s_count = 0; s_count <= num_light; ++s_count) {
      if (s_count + t - 2 > max_depth_) break;
      if (s_count == 0) {
        // The camera subpath reached an emitter.
        if (pt.type != Vertex::Type::kSurface) continue;
        const Shape& shape = scene_.shapes[size_t(pt.shape)];
        if (shape.emission.IsBlack() || !InRange(pt.order)) continue;
        const RGB value = pt.beta * AreaLightEmitted(shape, pt.n, Normalize(pt_minus.p - pt.p));
        if (value.IsBlack()) continue;
        AssemblePath(nullptr, 0, nullptr, cam.data(), t, camera_sums, 0, m);
        m.mis[0].pl = sampler_.LightOriginPdf(pt);
        m.mis[1].pl = SubpathSampler::ConvertDensity(
                          sampler_.EmissionPdfDir(pt, Normalize(pt_minus.p - pt.p)), pt, pt_minus) *
                      pt_minus.flight_rev;
        Add(image, pixel, pt.order, value * Weight(m, {upbp::kBpt, 0}, s.mis), upbp::kBpt);
        continue;
      }
      if (pt.delta) break;
      SubpathSampler::ConnectionDensities conn;
      RGB value;
      Vertex sampled;
      const Vertex* qs = nullptr;
      const Vertex* qs_minus = nullptr;
      int order = 0;
      if (s_count == 1) {
        // Next-event estimation from the camera vertex.
        if (!InRange(pt.order)) continue;
        value = sampler_.NextEvent(pt, pt_minus, rng, &sampled, &conn);
        order = pt.order;
        qs = &sampled;
      } else {
        qs = &lig[s_count - 1];
        qs_minus = &lig[s_count - 2];
        if (qs->delta) continue;
        const Vec3 d = pt.p - qs->p;
        const double dist = Length(d);
        if (dist == 0) continue;
        const Vec3 w = d / dist;  // from the light side toward the camera side
        order = qs->order + pt.order;
        if (!InRange(order)) continue;
        const RGB fl = sampler_.Scatter(*qs, *qs_minus, w) * (qs->oriented() ? std::abs(Dot(w, qs->n)) : 1.0);
        const RGB fc = sampler_.Scatter(pt, pt_minus, -w) * (pt.oriented() ? std::abs(Dot(w, pt.n)) : 1.0);
        if (fl.IsBlack() || fc.IsBlack()) continue;
        const Ray shadow = ShadowRayBetween(qs->p, qs->n, pt.p, pt.n);
        const RGB tr =
            sampler_.ConnectionTransmittance(shadow, qs->stack, qs->is_medium(), pt.is_medium(), &conn, true);
        if (tr.IsBlack()) continue;
        value = qs->beta * fl * tr * fc * pt.beta / (dist * dist);
      }
      if (value.IsBlack()) continue;
      // The full path: lig[0..s) (or the sampled light vertex), then cam[t-1..0].
      const int sc = s_count;
      AssemblePath(sc == 1 ? &sampled : lig, sc, sc == 1 ? nullptr : light_sums, cam.data(), t, camera_sums,
                   0, m);
      MisVertex& x_pt = m.mis[size_t(sc)];
      MisVertex& x_ptm = m.mis[size_t(sc + 1)];
      MisVertex& x_qs = m.mis[size_t(sc - 1)];
      x_pt.pl = sampler_.Pdf(*qs, qs_minus, pt) * conn.toward_camera_end;
      x_pt.l_beam = conn.beam_ratio_camera_end;
      x_ptm.pl = sampler_.Pdf(pt, qs, pt_minus) * pt_minus.flight_rev;
      x_qs.pc = sampler_.Pdf(pt, &pt_minus, *qs) * conn.toward_light_end;
      x_qs.c_beam = conn.beam_ratio_light_end;
      if (qs_minus) m.mis[size_t(sc - 2)].pc = sampler_.Pdf(*qs, &pt, *qs_minus) * qs_minus->flight_rev;
      Add(image, pixel, order, value * Weight(m, {upbp::kBpt, sc}, s.mis), upbp::kBpt);
    }
  }
}

void UpbpIntegrator::LightTrace(const upbp::MisSettings& settings, const Vertex* lig, int num_light,
                                const double* light_sums, std::vector<UpbpPassState::Chunk::Splat>& out,
                                MisScratch& m) const {
  Vertex camera;
  camera.type = Vertex::Type::kCamera;
  camera.p = scene_.camera.eye;
  camera.pdf_fwd = 1;
  for (int s = 1; s <= num_light && s - 1 <= max_depth_; ++s) {
    const Vertex& qs = lig[s - 1];
    if (!InRange(qs.order)) continue;
    Camera::Connection c;
    SubpathSampler::ConnectionDensities conn;
    const RGB value = sampler_.CameraConnection(lig, s, &c, &conn) / double(light_paths_);
    if (value.IsBlack()) continue;
    AssemblePath(lig, s, light_sums, &camera, 1, nullptr, 0, m);
    m.mis[size_t(s - 1)].pc = sampler_.Pdf(camera, nullptr, qs) * conn.toward_light_end;
    m.mis[size_t(s - 1)].c_beam = conn.beam_ratio_light_end;
    if (s >= 2) m.mis[size_t(s - 2)].pc = sampler_.Pdf(qs, &camera, lig[s - 2]) * lig[s - 2].flight_rev;
    out.push_back({c.pixel, qs.order, value * Weight(m, {upbp::kBpt, s}, settings)});
  }
}

void UpbpIntegrator::MergePoints(int pixel, const UpbpPassState& s, CameraScratch& scratch,
                                 PassImage& image) const {
  const std::vector<Vertex>& cam = scratch.camera;
  MisScratch& m = scratch.mis;
  const double* camera_sums = CameraSums(scratch);
  const double inv_pp3d = 1.0 / s.mis.pp3d_factor, inv_surf = 1.0 / s.mis.surf_factor;
  for (int k = 1; k < int(cam.size()); ++k) {
    const Vertex& c = cam[size_t(k)];
    const Vertex& c_prev = cam[size_t(k - 1)];
    const bool medium = c.is_medium();
    if (medium ? !(estimators_ & upbp::kPp3d) : (c.delta || !(estimators_ & upbp::kSurf))) continue;
    if (!medium && c.type != Vertex::Type::kSurface) continue;
    const Vec3 w_cam = Normalize(c_prev.p - c.p);  // toward the camera
    RGB camera_beta = c.beta;
    if (medium) camera_beta = SafeDivide(c.beta, scene_.media[size_t(c.medium)].sigma_s);  // sigma_s once
    const upbp::Estimator e = medium ? upbp::kPp3d : upbp::kSurf;
    auto visit = [&](uint32_t photon) {
      const uint32_t vi = medium ? s.medium_photons[photon] : s.surface_photons[photon];
      const Vertex& lv = s.vertices[vi];
      if (medium && lv.medium != c.medium) return;
      const Vertex* lig = LightPath(s, s.vertex_path[vi]);
      const int i = int(&lv - lig);
      if (i + k - 1 > max_depth_) return;
      const int order = lv.order + c_prev.order;
      if (!InRange(order)) return;
      const Vertex& l_prev = lig[i - 1];
      const Vec3 w_light = Normalize(lv.p - l_prev.p);  // direction of travel into the photon
      const RGB f =
          medium ? RGB(HenyeyGreenstein(Dot(w_light, w_cam), lv.g)) : sampler_.ScatterDirs(c, w_light, w_cam);
      if (f.IsBlack()) return;
      const RGB value = lv.beta * f * camera_beta * (medium ? inv_pp3d : inv_surf);
      // Full path: lig[0..i] (the photon is x_i), then cam[k-1..0].
      AssemblePath(lig, i + 1, LightSums(s, lig), cam.data(), k, camera_sums, 0, m);
      MisVertex& xi = m.mis[size_t(i)];
      // The camera's density at the photon, not at its own vertex c: every
      // technique must weigh the same path (its vertices the photon's
      // positions), or the weights stop summing to 1 wherever 1/d^2 varies
      // within the radius. The flight factor is c's.
      const Vertex* c_prev2 = k >= 2 ? &cam[size_t(k - 2)] : nullptr;
      const double at_c = sampler_.Pdf(c_prev, c_prev2, c);
      xi.pc = at_c > 0 ? c.pdf_fwd *
                             SubpathSampler::ConvertDensity(
                                 sampler_.PdfDir(c_prev, c_prev2, Normalize(lv.p - c_prev.p)), c_prev, lv.p,
                                 medium ? Vec3() : lv.n) /
                             at_c
                       : c.pdf_fwd;
      xi.c_beam = c.beam_ratio_fwd;
      const Vertex& at = medium ? lv : c;  // the scattering vertex whose densities apply
      m.mis[size_t(i - 1)].pc = SubpathSampler::ConvertDensity(
                                    sampler_.PdfDirs(at, -w_cam, Normalize(l_prev.p - lv.p)), lv, l_prev) *
                                l_prev.flight_rev;
      m.mis[size_t(i + 1)].pl = SubpathSampler::ConvertDensity(
                                    sampler_.PdfDirs(at, w_light, Normalize(c_prev.p - lv.p)), lv, c_prev) *
                                c_prev.flight_rev;
      Add(image, pixel, order, value * Weight(m, {e, i}, s.mis), e);
    };
    if (medium) {
      s.medium_grid.Query(c.p, visit);
    } else {
      s.surface_grid.Query(c.p, visit);
    }
  }
}

void UpbpIntegrator::MergeQueryBeams(int pixel, const UpbpPassState& s, CameraScratch& scratch,
                                     PassImage& image) const {
  const std::vector<Vertex>& cam = scratch.camera;
  MisScratch& m = scratch.mis;
  const double* camera_sums = CameraSums(scratch);
  const double max_length = 2 * scene_radius_;
  const double r_pb2d2 = s.r_pb2d * s.r_pb2d, r_bb1d2 = s.r_bb1d * s.r_bb1d;
  const double inv_pb2d = 1.0 / s.mis.pb2d_factor, inv_bb1d = 1.0 / s.mis.bb1d_factor;
  for (const WalkPiece& q : scratch.pieces) {
    const Medium& medium = scene_.media[size_t(q.medium)];
    const double length = std::min(short_query_beams_ ? std::min(q.t_event, q.t_end) : q.t_end, max_length);
    if (!(length > 0)) continue;
    const int v = q.vertex;  // the camera vertex the query beam's segment starts from
    const Vertex& cv = cam[size_t(v)];
    auto query_flight = [&](double t) {
      return AtDistance(q, medium, t, short_query_beams_, short_photon_beams_);
    };

    if (estimators_ & upbp::kPb2d) {
      s.photon_bvh.QuerySegment(q.o, q.d, length, [&](uint32_t photon) {
        const Vec3& p = s.medium_positions[photon];
        const double t = Dot(p - q.o, q.d);
        if (t < 0 || t > length || LengthSquared(p - q.o - q.d * t) > r_pb2d2) return;
        const uint32_t vi = s.medium_photons[photon];
        const Vertex& lv = s.vertices[vi];
        if (lv.medium != q.medium) return;
        const Vertex* lig = LightPath(s, s.vertex_path[vi]);
        const int i = int(&lv - lig);
        if (i + v > max_depth_) return;
        const int order = lv.order + cv.order;
        if (!InRange(order)) return;
        const Vertex& l_prev = lig[i - 1];
        const Vec3 w_light = Normalize(lv.p - l_prev.p);
        const PieceFlight fl = query_flight(t);
        const double p_beam = short_query_beams_ ? fl.pass : 1.0;
        if (!(p_beam > 0)) return;
        const RGB value =
            q.beta * fl.tr * (HenyeyGreenstein(Dot(w_light, -q.d), lv.g) * inv_pb2d / p_beam) * lv.beta;
        // Full path: lig[0..i], then cam[v..0].
        AssemblePath(lig, i + 1, LightSums(s, lig), cam.data(), v + 1, camera_sums, 0, m);
        MisVertex& xi = m.mis[size_t(i)];
        // At the photon's position (see MergePoints): the direction toward it, not the ray's.
        const Vertex* cv_prev = v >= 1 ? &cam[size_t(v - 1)] : nullptr;
        xi.pc = q.pdf_dir > 0 ? SubpathSampler::ConvertDensity(
                                    sampler_.PdfDir(cv, cv_prev, Normalize(lv.p - cv.p)), cv, lv.p, Vec3()) *
                                    fl.fwd
                              : 0;
        xi.c_beam = fl.fwd_beam_ratio;
        m.mis[size_t(i - 1)].pc = SubpathSampler::ConvertDensity(
                                      sampler_.PdfDirs(lv, q.d, Normalize(l_prev.p - lv.p)), lv, l_prev) *
                                  l_prev.flight_rev;
        MisVertex& x_next = m.mis[size_t(i + 1)];
        x_next.pl =
            SubpathSampler::ConvertDensity(sampler_.PdfDirs(lv, w_light, Normalize(cv.p - lv.p)), lv, cv) *
            fl.rev;
        x_next.l_beam = fl.rev_beam_ratio;
        Add(image, pixel, order, value * Weight(m, {upbp::kPb2d, i}, s.mis), upbp::kPb2d);
      });
    }

    if (estimators_ & upbp::kBb1d) {
      s.beam_bvh.QuerySegment(q.o, q.d, length, [&](uint32_t chunk) {
        const UpbpPassState::BeamChunk& bc = s.beam_chunks[chunk];
        const WalkPiece& b = s.beams[bc.beam];
        if (b.medium != q.medium) return;
        // Closest points of the two lines: b.o + tl b.d and q.o + tc q.d.
        const Vec3 w0 = b.o - q.o;
        const double cos_bq = Dot(b.d, q.d), sin2 = 1 - cos_bq * cos_bq;
        if (sin2 < 1e-12) return;  // parallel beams: the 1D kernel's Jacobian vanishes
        const double db = Dot(b.d, w0), dq = Dot(q.d, w0);
        const double tl = (cos_bq * dq - db) / sin2, tc = (dq - cos_bq * db) / sin2;
        if (tl < bc.t0 || tl >= bc.t1 || tc < 0 || tc > length) return;
        if (LengthSquared(b.o + b.d * tl - q.o - q.d * tc) > r_bb1d2) return;
        const Vertex* lig = LightPath(s, s.beam_path[bc.beam]);
        const int vl = b.vertex;
        if (vl + v + 1 > max_depth_) return;
        const int order = lig[vl].order + 1 + cv.order;
        if (!InRange(order)) return;
        const double sin_theta = std::sqrt(sin2);
        const PieceFlight fb = AtDistance(b, medium, tl, short_photon_beams_, short_query_beams_);
        const PieceFlight fq = query_flight(tc);
        const double pb = short_photon_beams_ ? fb.pass : 1.0, pq = short_query_beams_ ? fq.pass : 1.0;
        if (!(pb > 0 && pq > 0)) return;
        const RGB value = b.beta * fb.tr * medium.sigma_s * q.beta * fq.tr *
                          (HenyeyGreenstein(Dot(b.d, -q.d), medium.g) * inv_bb1d / (sin_theta * pb * pq));
        // Full path: lig[0..vl], the merged point, cam[v..0].
        AssemblePath(lig, vl + 1, LightSums(s, lig), cam.data(), v + 1, camera_sums, 1, m);
        const int i = vl + 1;
        const Vec3 x = q.o + q.d * tc;
        m.pos[size_t(i)] = x;
        MisVertex& xi = m.mis[size_t(i)];
        xi.medium = true;
        xi.pl = SubpathSampler::ConvertDensity(b.pdf_dir, lig[vl], x, Vec3()) * fb.fwd;
        xi.l_beam = fb.fwd_beam_ratio;
        xi.pc = SubpathSampler::ConvertDensity(q.pdf_dir, cv, x, Vec3()) * fq.fwd;
        xi.c_beam = fq.fwd_beam_ratio;
        Vertex merged;
        merged.type = Vertex::Type::kMedium;
        merged.p = x;
        merged.g = medium.g;
        MisVertex& x_prev = m.mis[size_t(i - 1)];
        x_prev.pc = SubpathSampler::ConvertDensity(sampler_.PdfDirs(merged, q.d, Normalize(lig[vl].p - x)),
                                                   merged, lig[vl]) *
                    fb.rev;
        x_prev.c_beam = fb.rev_beam_ratio;
        MisVertex& x_next = m.mis[size_t(i + 1)];
        x_next.pl =
            SubpathSampler::ConvertDensity(sampler_.PdfDirs(merged, b.d, Normalize(cv.p - x)), merged, cv) *
            fq.rev;
        x_next.l_beam = fq.rev_beam_ratio;
        Add(image, pixel, order, value * Weight(m, {upbp::kBb1d, i}, s.mis), upbp::kBb1d);
      });
    }
  }
}

}  // namespace haze
