#include "integrators/common/mnee.h"

#include <cmath>

#include "engine/core/frame.h"
#include "engine/scene/lights.h"
#include "engine/scene/materials.h"
#include "integrators/common/media_sampling.h"

namespace haze {

namespace {
constexpr int kMaxIterations = 24;
constexpr double kDifference = 1e-6;  // central-difference step in w (rad)
constexpr double kMaxUpdate = 0.3;    // largest Newton update of w (rad)
constexpr double kTolerance = 1e-9;   // residual: radians, or distances relative to the light's

// The ray from p along w, through index-matched boundaries, refracted at its
// first dielectric hit.
struct Refraction {
  Vec3 x, n;          // the hit and its geometric normal
  Vec3 wl;            // refracted direction of travel on the light's side, reversed: from x away
  RGB tr;             // transmittance from p to x
  double factor = 0;  // Fresnel transmittance x (n_p / n_light)^2
  MediumStack stack;  // on the light's side
};

// The first dielectric hit of the ray from p along w, through index-matched
// boundaries: its transmittance so far and the stack beyond the hit.
bool FirstDielectric(const Scene& scene, const Vec3& p, const Vec3& w, MediumStack* stack, SurfaceHit* hit,
                     double* ior, RGB* tr) {
  Vec3 origin = p;
  *tr = RGB(1.0);
  for (int crossing = 0; crossing < 64; ++crossing) {
    if (!scene.Intersect(Ray{origin, w, kInf}, hit)) return false;
    const int medium = stack->Current();
    if (medium >= 0) *tr *= scene.media[size_t(medium)].Transmittance(hit->t);
    if (tr->IsBlack()) return false;
    const Material& material = scene.MaterialAt(*hit);
    stack->Cross(scene, hit->shape, hit->n, w);
    if (material.type == MaterialType::kDielectric) {
      *ior = material.ior;
      return Dot(w, hit->n) != 0;
    }
    if (material.type != MaterialType::kNull) return false;
    origin = hit->p + w * SurfaceEpsilon(hit->p);
  }
  return false;
}

bool TraceRefraction(const Scene& scene, const Vec3& p, const Vec3& w, MediumStack stack, Refraction* out) {
  SurfaceHit hit;
  double ior;
  RGB tr;
  if (!FirstDielectric(scene, p, w, &stack, &hit, &ior, &tr)) return false;
  const double cos_n = Dot(w, hit.n);  // > 0: leaving the shape
  // Traced from p, so p's side is the incident one: eta = n_light / n_p.
  const double eta = cos_n > 0 ? 1.0 / ior : ior;
  const auto wl = Refract(-w, cos_n > 0 ? -hit.n : hit.n, eta);
  if (!wl) return false;  // total internal reflection
  out->x = hit.p;
  out->n = hit.n;
  out->wl = *wl;
  out->tr = tr;
  out->factor = (1.0 - FresnelDielectric(Dot(-w, hit.n), ior)) / (eta * eta);
  out->stack = stack;
  return true;
}

// The seed: the light's ray through the straight line's crossing x0,
// refracted toward p. Exact for a directional light through a plane, and,
// unlike the straight line itself, never past the critical angle from a
// denser medium.
Vec3 Seed(const Scene& scene, const Light& light, const Vec3& p, const MediumStack& stack,
          const Vec3& straight) {
  MediumStack beyond = stack;
  SurfaceHit hit;
  double ior;
  RGB tr;
  if (!FirstDielectric(scene, p, straight, &beyond, &hit, &ior, &tr)) return straight;
  const Vec3 to_light =
      light.type == LightType::kDirectional ? -light.direction : Normalize(light.position - hit.p);
  const double cos_n = Dot(to_light, hit.n);               // > 0: the light outside the shape
  if (cos_n * Dot(straight, hit.n) <= 0) return straight;  // the light is on p's side of the face
  const auto inside = Refract(to_light, cos_n > 0 ? hit.n : -hit.n, cos_n > 0 ? ior : 1.0 / ior);
  return inside ? -*inside : straight;
}

// The constraint: for a point light, where the refracted ray crosses the
// plane through the light normal to axis.n (zero when it passes through the
// light); for a directional light, the refracted direction's components
// normal to axis.n, the direction toward the light.
struct Constraint {
  const Scene& scene;
  const Vec3& p;
  const MediumStack& stack;
  bool directional;
  Vec3 light_position;

  /// The residual of a traced path rf.
  bool Residual(const Refraction& rf, const Frame& axis, double r[2]) const {
    const double c = Dot(rf.wl, axis.n);
    if (c <= 1e-3) return false;  // away from the light, or grazing its plane
    Vec3 q = rf.wl;
    if (!directional) {
      const double s = Dot(light_position - rf.x, axis.n) / c;
      if (s <= 0) return false;
      q = rf.x + rf.wl * s - light_position;
    }
    r[0] = Dot(q, axis.s);
    r[1] = Dot(q, axis.t);
    return std::isfinite(r[0]) && std::isfinite(r[1]);
  }
  /// Traces the path along w into rf, then its residual.
  bool Evaluate(const Vec3& w, const Frame& axis, Refraction* rf, double r[2]) const {
    return TraceRefraction(scene, p, w, stack, rf) && Residual(*rf, axis, r);
  }
};
}  // namespace

bool SampleManifoldLight(const Scene& scene, const Light& light, const Vec3& p, const MediumStack& stack,
                         ManifoldLightSample* out) {
  if (light.type == LightType::kArea) return false;
  const bool directional = light.type == LightType::kDirectional;
  const Constraint constraint{scene, p, stack, directional, light.position};
  // The straight line toward the light seeds the walk.
  Vec3 w = directional ? -light.direction : light.position - p;
  if (!(LengthSquared(w) > 0)) return false;
  w = Seed(scene, light, p, stack, Normalize(w));
  Refraction rf;  // the path at w, traced once per iteration
  if (!TraceRefraction(scene, p, w, stack, &rf)) return false;
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    const Vec3 toward = directional ? -light.direction : light.position - rf.x;
    const double scale = directional ? 1.0 : Length(toward);
    if (!(scale > 0)) return false;
    const Frame axis(toward / scale);
    double r0[2];
    if (!constraint.Residual(rf, axis, r0)) return false;

    // d r / d w, w moved by (a, b) in its own tangent frame (solid angle da db).
    const Frame frame(w);
    double jac[2][2];
    for (int k = 0; k < 2; ++k) {
      const Vec3 e = (k == 0 ? frame.s : frame.t) * kDifference;
      Refraction ignored;
      double plus[2], minus[2];
      if (!constraint.Evaluate(Normalize(w + e), axis, &ignored, plus) ||
          !constraint.Evaluate(Normalize(w - e), axis, &ignored, minus))
        return false;
      jac[0][k] = (plus[0] - minus[0]) / (2 * kDifference);
      jac[1][k] = (plus[1] - minus[1]) / (2 * kDifference);
    }
    const double det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
    if (!(std::abs(det) > 0) || !std::isfinite(det)) return false;

    const double residual = std::hypot(r0[0], r0[1]);
    if (residual < kTolerance * scale) {
      // Converged: rf holds the path at w, det the generalized geometric term.
      LightSample ls;
      if (!SampleLight(light, scene.shapes, rf.x, {0.5, 0.5}, &ls)) return false;
      const Vec3 wl = directional ? rf.wl : ls.wi;
      const double distance = directional ? kInf : ls.distance;
      const RGB tr = ShadowTransmittance(scene, OffsetRayOrigin(rf.x, rf.n, wl), wl, distance, rf.stack);
      if (tr.IsBlack()) return false;
      // Point and spot: ls.radiance = I / d^2, so I = ls.radiance d^2.
      const double emitted = directional ? 1.0 : ls.distance * ls.distance;
      out->wi = w;
      out->x = rf.x;
      out->weight = rf.tr * tr * ls.radiance * (rf.factor * emitted / std::abs(det));
      out->iterations = iteration + 1;
      return out->weight.IsFinite();
    }

    // Newton update -J^-1 r, capped, halved until the residual drops.
    double da = -(jac[1][1] * r0[0] - jac[0][1] * r0[1]) / det;
    double db = -(jac[0][0] * r0[1] - jac[1][0] * r0[0]) / det;
    const double length = std::hypot(da, db);
    if (length > kMaxUpdate) {
      da *= kMaxUpdate / length;
      db *= kMaxUpdate / length;
    }
    bool improved = false;
    for (int halving = 0; halving < 12 && !improved; ++halving, da *= 0.5, db *= 0.5) {
      const Vec3 next = Normalize(w + frame.s * da + frame.t * db);
      Refraction trial;
      double r[2];
      if (constraint.Evaluate(next, axis, &trial, r) && std::hypot(r[0], r[1]) < residual) {
        w = next;
        rf = trial;
        improved = true;
      }
    }
    if (!improved) return false;
  }
  return false;
}

}  // namespace haze
