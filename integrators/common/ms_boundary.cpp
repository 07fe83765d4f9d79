#include "integrators/common/ms_boundary.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "mstables/table_set.h"

namespace haze {

namespace {
constexpr double kFarRoulette = 8;

// The image of the source at p with axis w: mirrored across the plane
// through b.p + z_b n with normal n (outward).
void MirrorSource(const Vec3& p, const Vec3& w, const BoundaryPoint& b, double z_b, Vec3* p_image,
                  Vec3* w_image) {
  const Vec3& n = b.n;
  const double h = Dot(p - b.p, n) - z_b;  // signed height of the source over that plane
  *p_image = p - n * (2 * h);
  *w_image = w - n * (2 * Dot(w, n));
}
}  // namespace

const BoundaryModel LookupBoundary::kUnboundedModel{};

MsBoundary ParseMsBoundary(const std::string& name) {
  if (name == "none") return MsBoundary::kNone;
  if (name == "image") return MsBoundary::kImage;
  if (name == "halfspace") return MsBoundary::kHalfspace;
  throw std::invalid_argument("ms_boundary: \"" + name + "\" is not one of none, image, halfspace");
}

MsBoundaryContext MakeBoundaryContext(const Scene& scene, int medium_index, MsBoundary mode,
                                      const TableSet* tables) {
  MsBoundaryContext ctx;
  ctx.mode = mode;
  ctx.accel = scene.accel.get();
  ctx.medium = medium_index;
  if (mode == MsBoundary::kNone) return ctx;
  const Medium& medium = scene.media[size_t(medium_index)];
  ctx.shapes.resize(scene.shapes.size());
  for (size_t s = 0; s < scene.shapes.size(); ++s) {
    const Shape& shape = scene.shapes[s];
    if (shape.interior_medium != medium_index) continue;
    const double ior = BoundaryIor(scene, shape);
    double a = 1;
    if (mode == MsBoundary::kImage && ior != 1) {
      const double f_dr = DiffuseFresnelReflectance(ior);
      a = (1 + f_dr) / (1 - f_dr);
    }
    if (shape.type != ShapeType::kSphere) ctx.exact = false;
    BoundaryModel& model = ctx.shapes[s];
    model.holds = true;
    for (int c = 0; c < 3; ++c) {
      // z_b = 2 A D in scene units; the half-space gain is relative to
      // exactly this plane at A = 1, so both take it from one function.
      const double sigma_t = medium.sigma_t[c];
      model.z_b[c] =
          sigma_t > 0 ? a * HalfspaceImageDistance(medium.sigma_s[c] / sigma_t, medium.g) / sigma_t : 0.0;
      if (mode == MsBoundary::kHalfspace && medium.sigma_s[c] > 0) {
        model.gain[size_t(c)] = tables ? tables->ForMedium(medium_index).Gain(ior, c) : nullptr;
        if (!model.gain[size_t(c)])
          throw std::invalid_argument("ms_boundary halfspace: no half-space gain for medium \"" +
                                      medium.name + "\" at the boundary \"" + shape.name +
                                      "\" (tables built without halfspace_gains)");
      }
    }
  }
  return ctx;
}

void PrepareSegmentBoundaries(const MsBoundaryContext& ctx, const Vec3& o, const Vec3& d, double tmax,
                              SegmentBoundaries* out) {
  out->n = 0;
  if (ctx.mode == MsBoundary::kNone || ctx.exact || !std::isfinite(tmax) || !(tmax > 0)) return;
  out->n = SegmentBoundaries::kPoints;
  out->dt = tmax / out->n;
  for (int i = 0; i < out->n; ++i)
    out->found[i] = ctx.accel->ClosestBoundary(o + d * ((i + 0.5) * out->dt), ctx.medium, &out->at[i]);
}

bool BoundaryNear(const MsBoundaryContext& ctx, const SegmentBoundaries* segment, const Vec3& x, double t,
                  BoundaryPoint* b) {
  if (!segment || segment->n == 0) return ctx.accel->ClosestBoundary(x, ctx.medium, b);
  const int i = std::clamp(int(t / segment->dt), 0, segment->n - 1);
  if (!segment->found[i]) return false;
  *b = segment->at[i];
  b->distance = std::max(0.0, Dot(b->p - x, b->n));  // to the plane through p with normal n
  b->p = x + b->n * b->distance;
  return true;
}

bool BoundaryFor(const MsBoundaryContext& ctx, const SourcePlane* plane, const SegmentBoundaries* segment,
                 const Vec3& x, double t, BoundaryPoint* b) {
  if (!plane || plane->shape < 0 || size_t(plane->shape) >= ctx.shapes.size() ||
      !ctx.shapes[size_t(plane->shape)].holds)
    return BoundaryNear(ctx, segment, x, t, b);
  // The plane through the source's entry point s that puts x at its own
  // depth d_x below the boundary (Frisvad et al. 2014's modified tangent
  // plane, generalised to x inside): unit n with n . (x - s) = -d_x,
  // otherwise as close as it can be to the mean of the two points'
  // normals. Flat boundaries give their plane exactly; on a curved one the
  // tangent plane at s would put x, which lies under it by about
  // r^2 / 2R, that much too deep.
  BoundaryPoint near;
  const Vec3 v = x - plane->p;
  const double v2 = Dot(v, v);
  if (BoundaryNear(ctx, segment, x, t, &near) && Dot(near.n, plane->n) > 0 && v2 > 0) {
    const double inv_len = 1 / std::sqrt(v2);
    const Vec3 v_hat = v * inv_len;
    const Vec3 mean = plane->n + near.n;
    const Vec3 across = mean - v_hat * Dot(mean, v_hat);
    const double across2 = Dot(across, across);
    if (across2 > 1e-12) {
      const double c = std::clamp(-near.distance * inv_len, -1.0, 1.0);  // n . v_hat
      b->n = v_hat * c + across * (std::sqrt(1 - c * c) / std::sqrt(across2));
      b->shape = plane->shape;
      b->distance = near.distance;
      b->p = x + b->n * b->distance;
      return true;
    }
  }
  b->n = plane->n;  // x at s, or the two normals too far apart: s's tangent plane
  b->shape = plane->shape;
  b->distance = std::max(0.0, Dot(plane->p - x, plane->n));  // depth of x below the plane
  b->p = x + plane->n * b->distance;
  return true;
}

double BoundedSegmentLookup(const MsTable& table, double sigma_t, const Vec3& p, const Vec3& w, double length,
                            const Vec3& x, const Vec3& w_o, MsBoundary mode, const BoundaryPoint& b,
                            const BoundaryModel& model, int c, double u_far) {
  if (mode == MsBoundary::kNone) return table.LookupSegment(p, w, length, sigma_t, x, w_o);
  Vec3 p_image, w_image;
  MirrorSource(p, w, b, model.z_b[c], &p_image, &w_image);
  double s = table.Lookup(p, w, sigma_t, x, w_o) - table.Lookup(p_image, w_image, sigma_t, x, w_o);
  // The far ends (MsTable::LookupSegment's linearity) weigh exp(-sigma_t
  // length): taken with probability q = min(1, 8 exp(-sigma_t length)) and
  // weighted 1 / q, unbiased, so that long chords do not pay two more
  // lookups for a term of a few per mille.
  const double far = std::exp(-sigma_t * length);
  const double q = std::min(1.0, kFarRoulette * far);
  if (far > 0 && u_far < q)
    s -= far / q *
         (table.Lookup(p + w * length, w, sigma_t, x, w_o) -
          table.Lookup(p_image + w_image * length, w_image, sigma_t, x, w_o));
  if (const HalfspaceGain* gain = model.gain[size_t(c)])
    s *= gain->Evaluate(sigma_t * b.distance, -Dot(w_o, b.n));
  return s;
}

LookupBoundary BoundaryForLookup(const MsBoundaryContext& ctx, const SourcePlane* plane,
                                 const SegmentBoundaries* segment, const Vec3& x, double t) {
  LookupBoundary out;
  if (ctx.mode == MsBoundary::kNone || !BoundaryFor(ctx, plane, segment, x, t, &out.point)) return out;
  out.mode = ctx.mode;
  out.model = &ctx.shapes[size_t(out.point.shape)];
  return out;
}

double BoundedPointLookup(const MsTable& table, double sigma_t, const Vec3& p, const Vec3& w, const Vec3& x,
                          const Vec3& w_o, MsBoundary mode, const BoundaryPoint& b,
                          const BoundaryModel& model, int c) {
  if (mode == MsBoundary::kNone) return table.Lookup(p, w, sigma_t, x, w_o);
  Vec3 p_image, w_image;
  MirrorSource(p, w, b, model.z_b[c], &p_image, &w_image);
  double s = table.Lookup(p, w, sigma_t, x, w_o) - table.Lookup(p_image, w_image, sigma_t, x, w_o);
  if (const HalfspaceGain* gain = model.gain[size_t(c)])
    s *= gain->Evaluate(sigma_t * b.distance, -Dot(w_o, b.n));
  return s;
}

}  // namespace haze
