// Camera and light subpaths for the bidirectional integrators (bdpt, upbp):
// the random walk that records every vertex with the densities MIS needs in
// both directions, and the evaluations connections need (scattering,
// densities of a vertex as the other side would sample it, transmittance
// of a connection with its free-flight densities).
//
// Densities are in area measure at oriented (surface) vertices and in volume
// measure at medium vertices, and include the free-flight densities of every
// medium piece a segment crosses (the one-sample spectral mixture of
// SampleFreeFlight: an event density at medium vertices, a pass probability
// through to surfaces). Beam densities (upbp's photon and query beams) are
// the same without the distance sampling of the last piece: a beam covers a
// point whether or not the flight stopped there (long beams), or when the
// flight passed it (short beams: the pass probability to it).
#pragma once

#include <array>
#include <vector>

#include "engine/core/rng.h"
#include "engine/scene/medium_stack.h"
#include "engine/scene/scene.h"
#include "integrators/common/media_sampling.h"

namespace haze {

struct PathVertex {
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
  // Medium vertices: beam density / density (see the top) of the forward
  // and the reverse sampling; a ratio of flight factors, so it is defined
  // even where the direction density is a delta.
  double beam_ratio_fwd = 0, beam_ratio_rev = 0;
  int shape = -1, light = -1;
  int medium = -1;  // medium vertices: which medium
  double g = 0;     // medium vertices
  int order = 0;    // medium vertices on this subpath up to and including this one
  MediumStack stack;
  bool oriented() const { return !IsZero(n); }
  bool is_medium() const { return type == Type::kMedium; }
};

/// The media a segment between two vertices crosses, in order (vacuum parts
/// left out: their free-flight density is 1). 64 pieces, as many as a shadow
/// ray may cross; beyond that (pathological nesting) pieces are ignored.
struct FlightSegment {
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
  /// Density of free-flight sampling over the segment toward its end (or,
  /// reversed, toward its start), ending with an event when that end is a
  /// medium vertex and passing through otherwise.
  double Density(bool toward_end, bool end_is_medium) const {
    double d = 1;
    for (int k = 0; k < count; ++k) {
      const bool at_end = toward_end ? k == count - 1 : k == 0;
      d *= at_end && end_is_medium ? pieces[size_t(k)].event : pieces[size_t(k)].pass;
    }
    return d;
  }
  /// The beam density's flight factor toward a medium end: every piece but
  /// the last passed, and the last one passed up to the end (short beams) or
  /// covered whatever the flight did there (long beams: 1).
  double BeamDensity(bool toward_end, bool short_beams) const {
    double d = 1;
    for (int k = 0; k < count; ++k) {
      const bool at_end = toward_end ? k == count - 1 : k == 0;
      if (!at_end || short_beams) d *= pieces[size_t(k)].pass;
    }
    return d;
  }
  /// BeamDensity / Density toward a medium end (0 where the density underflows).
  double BeamRatio(bool toward_end, bool short_beams) const {
    const double d = Density(toward_end, true);
    return d > 0 ? BeamDensity(toward_end, short_beams) / d : 0;
  }
};

/// One straight piece of a subpath inside one medium: the walk entered it
/// at o (a vertex or an index-matched boundary) along unit d and sampled a
/// free flight there. A photon beam (light side) or query beam (camera
/// side) of upbp.
struct WalkPiece {
  int vertex = 0;  // index of the subpath vertex the segment starts from
  Vec3 o, d;
  double t_end = kInf;    // to the piece's end (the next surface)
  double t_event = kInf;  // to the sampled event; kInf when the flight passed the piece
  int medium = -1;
  RGB beta;  // subpath throughput at o
  // Flight densities of the segment's earlier pieces: passing them (either
  // direction), and reaching the segment's start vertex back through them
  // (its first piece ends in an event when that vertex is in a medium).
  double pass_before = 1, rev_before = 1;
  bool first = true;          // o is the start vertex itself
  bool start_medium = false;  // the start vertex is a medium vertex
  double pdf_dir = 0;         // solid-angle density of d at the start vertex (0: specular)
  // Not first: the beam ratio of reaching the start vertex back through the first piece.
  double start_beam_ratio = 0;
  MediumStack stack;
};

class SubpathSampler {
 public:
  struct Options {
    int max_depth = 32;
    int rr_depth = 8;
    int max_order = -1;  // stop after a vertex beyond this volume order (-1: none)
    // Beam densities of short (else long) photon beams (the light side's)
    // and query beams (the camera side's).
    bool short_photon_beams = true, short_query_beams = false;
  };
  SubpathSampler(const Scene& scene, const Options& options);

  /// Camera subpath through `ray` (vertex 0 is the camera). pieces: when
  /// given, the walk's medium pieces are appended there.
  int CameraSubpath(const Ray& ray, Rng& rng, std::vector<PathVertex>& path,
                    std::vector<WalkPiece>* pieces = nullptr) const;
  /// Light subpath (vertex 0 on a light chosen uniformly; empty without lights).
  int LightSubpath(Rng& rng, std::vector<PathVertex>& path, std::vector<WalkPiece>* pieces = nullptr) const;

  /// Density, in the measure of `next`, with which the walk leaving v
  /// (reached from prev) samples next (no free-flight factor).
  double Pdf(const PathVertex& v, const PathVertex* prev, const PathVertex& next) const;
  /// Solid-angle density of the walk leaving v (reached from prev) along unit w.
  double PdfDir(const PathVertex& v, const PathVertex* prev, const Vec3& w) const;
  /// Solid-angle density of scattering at v (a surface or medium vertex)
  /// from travel direction w_in into w_out.
  double PdfDirs(const PathVertex& v, const Vec3& w_in, const Vec3& w_out) const;
  /// pdf_dir converted to the measure of `to` (1/d^2, times |cos| at oriented ends).
  static double ConvertDensity(double pdf_dir, const PathVertex& from, const Vec3& to_p, const Vec3& to_n);
  static double ConvertDensity(double pdf_dir, const PathVertex& from, const PathVertex& to) {
    return ConvertDensity(pdf_dir, from, to.p, to.n);
  }
  double CameraPdfDir(const Vec3& w) const;
  /// Area density of the light subpath starting at an emitter point v (hit by a camera path).
  double LightOriginPdf(const PathVertex& v) const;
  /// Emission density (solid angle) of the area light point v toward w.
  double EmissionPdfDir(const PathVertex& v, const Vec3& w) const;
  /// f (BSDF or phase, no cosine) for light arriving from prev and leaving along w_next.
  RGB Scatter(const PathVertex& v, const PathVertex& prev, const Vec3& w_next) const;
  /// f for light arriving along unit w_in (direction of travel) and leaving along w_out.
  RGB ScatterDirs(const PathVertex& v, const Vec3& w_in, const Vec3& w_out) const;

  // Free-flight densities over a connection segment, for the MIS weights:
  // of reaching its light-side end from the camera side, and the reverse,
  // with the beam ratios (beam density / density) of the same.
  struct ConnectionDensities {
    double toward_light_end = 1, toward_camera_end = 1;
    double beam_ratio_light_end = 0, beam_ratio_camera_end = 0;
  };
  RGB ConnectionTransmittance(const Ray& ray, MediumStack stack, bool from_medium_vertex,
                              bool to_medium_vertex, ConnectionDensities* conn, bool from_light_side) const;

  /// Next-event estimation from camera vertex pt (reached from pt_minus):
  /// samples a light and returns pt.beta f tr Le / pdf (black when it sends
  /// nothing or is occluded), the sampled light vertex for the MIS weight
  /// (its pdf_fwd the light subpath's origin density) and the connection's
  /// densities.
  RGB NextEvent(const PathVertex& pt, const PathVertex& pt_minus, Rng& rng, PathVertex* sampled,
                ConnectionDensities* conn) const;

  /// Light tracing (t = 1): connects light vertex s - 1 of `light` to the
  /// camera and returns f tr W (the pixel measurement of one light path;
  /// black when it cannot, occluded or behind the camera), the pixel in
  /// `connection` and the connection's densities. s = 1 is the emitter itself.
  RGB CameraConnection(const PathVertex* light, int s, Camera::Connection* connection,
                       ConnectionDensities* conn) const;

  double light_select_pdf() const { return light_select_pdf_; }
  const MediumStack& camera_stack() const { return camera_stack_; }
  const Options& options() const { return options_; }

 private:
  int RandomWalk(Ray ray, RGB beta, double pdf_dir, MediumStack stack, TransportMode mode, Rng& rng,
                 std::vector<PathVertex>& path, int max_vertices, std::vector<WalkPiece>* pieces) const;

  const Scene& scene_;
  Options options_;
  double light_select_pdf_ = 0;
  std::vector<MediumStack> light_stacks_;
  MediumStack camera_stack_;
};

}  // namespace haze
