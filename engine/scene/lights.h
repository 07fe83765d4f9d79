// Light sources (PHYSICS.md): point (intensity, W/sr), spot (intensity and
// cone), directional (irradiance on a plane normal to it) and area lights
// (an emissive shape, emitted radiance, one-sided).
#pragma once

#include <vector>

#include "engine/core/math.h"
#include "engine/core/rgb.h"
#include "engine/scene/shapes.h"

namespace haze {

enum class LightType { kPoint, kSpot, kDirectional, kArea };

struct Light {
  LightType type = LightType::kPoint;
  Vec3 position;   // point, spot
  Vec3 direction;  // spot axis / direction of travel for directional (unit)
  RGB intensity;   // point, spot: W/sr
  RGB irradiance;  // directional: W/m^2 on a plane normal to `direction`
  double cos_falloff_start = 1, cos_total_width = 0;  // spot
  int shape = -1;                                     // area: index into Scene::shapes
  std::vector<double> triangle_cdf;                   // area meshes: normalised CDF over triangle areas
  double area = 0;                                    // area lights

  bool IsDelta() const { return type != LightType::kArea; }
};

/// What a light sends toward a reference point.
struct LightSample {
  Vec3 p;                  // point on the light (for directional: far along -direction)
  Vec3 n;                  // light surface normal (area lights)
  Vec3 wi;                 // unit direction from the reference point toward the light
  double distance = kInf;  // to p; infinite for directional lights
  RGB radiance;            // for area: emitted radiance L_e; for delta lights: the
                           // incident radiance's delta weight (I / d^2, or E)
  double pdf = 0;          // solid angle at the reference point; 1 for delta lights
  bool delta = false;
};

/// A light path's first vertex and direction (light tracing, BDPT).
struct LightEmission {
  Vec3 p;                           // origin on the light
  Vec3 n;                           // area lights: surface normal on the emitting side; else zero
  Vec3 d;                           // unit direction of travel
  RGB beta;                         // Le |cos| / (pdf_pos pdf_dir), or the delta-light equivalent
  double pdf_pos = 1, pdf_dir = 1;  // area measure / solid angle (delta parts count as 1)
};

/// Samples an emitted photon. scene_center and scene_radius bound the scene
/// (directional lights shoot from a disk of that radius).
bool SampleLightEmission(const Light& light, const std::vector<Shape>& shapes, const Vec3& scene_center,
                         double scene_radius, Point2 u_pos, Point2 u_dir, LightEmission* out);

/// Spot-light angular falloff (smooth step between the two cone cosines).
double SpotFalloff(const Light& light, const Vec3& w_from_light);

/// Samples the light as seen from ref. Returns false when the light sends nothing to ref.
bool SampleLight(const Light& light, const std::vector<Shape>& shapes, const Vec3& ref, Point2 u,
                 LightSample* out);

/// Solid-angle pdf at ref of SampleLight producing the point p with normal n on an area light.
double AreaLightPdf(const Light& light, const Vec3& ref, const Vec3& p, const Vec3& n);

/// Radiance leaving an area light's shape at a point with normal n toward direction w.
RGB AreaLightEmitted(const Shape& shape, const Vec3& n, const Vec3& w);

/// Uniform point on a shape (by area): position and outward-as-modelled normal.
void SampleShapeArea(const Shape& shape, const std::vector<double>& triangle_cdf, Point2 u, Vec3* p, Vec3* n);

/// Builds the CDF over triangle areas of a mesh shape.
std::vector<double> BuildTriangleCdf(const Shape& shape);

}  // namespace haze
