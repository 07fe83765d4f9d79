#include "engine/scene/lights.h"

#include <algorithm>

#include "engine/core/frame.h"

#include "engine/core/sampling.h"

namespace haze {

double SpotFalloff(const Light& light, const Vec3& w_from_light) {
  const double cos_theta = Dot(w_from_light, light.direction);
  if (cos_theta <= light.cos_total_width) return 0;
  if (cos_theta >= light.cos_falloff_start) return 1;
  const double t = (cos_theta - light.cos_total_width) / (light.cos_falloff_start - light.cos_total_width);
  return t * t * (3.0 - 2.0 * t);  // smoothstep
}

std::vector<double> BuildTriangleCdf(const Shape& shape) {
  std::vector<double> cdf(shape.triangles.size());
  double sum = 0;
  for (size_t i = 0; i < shape.triangles.size(); ++i) {
    sum += shape.TriangleArea(int(i));
    cdf[i] = sum;
  }
  for (double& c : cdf) c /= sum;
  if (!cdf.empty()) cdf.back() = 1.0;
  return cdf;
}

void SampleShapeArea(const Shape& shape, const std::vector<double>& triangle_cdf, Point2 u, Vec3* p,
                     Vec3* n) {
  if (shape.type == ShapeType::kSphere) {
    const Vec3 d = SampleUniformSphere(u);
    *p = shape.center + d * shape.radius;
    *n = d;
    return;
  }
  // Pick a triangle by area, then reuse the remainder of u.x inside it.
  const auto it = std::lower_bound(triangle_cdf.begin(), triangle_cdf.end(), u.x);
  const size_t tri = std::min<size_t>(size_t(it - triangle_cdf.begin()), triangle_cdf.size() - 1);
  const double lo = tri == 0 ? 0.0 : triangle_cdf[tri - 1];
  const double width = triangle_cdf[tri] - lo;
  const double ux = width > 0 ? Clamp((u.x - lo) / width, 0.0, std::nextafter(1.0, 0.0)) : 0.0;
  const Point2 b = SampleUniformTriangle({ux, u.y});
  const auto& t = shape.triangles[tri];
  const Vec3& p0 = shape.positions[t[0]];
  const Vec3& p1 = shape.positions[t[1]];
  const Vec3& p2 = shape.positions[t[2]];
  *p = p0 * b.x + p1 * b.y + p2 * (1.0 - b.x - b.y);
  *n = shape.TriangleNormal(int(tri));
}

RGB AreaLightEmitted(const Shape& shape, const Vec3& n, const Vec3& w) {
  const double c = Dot(n, w);
  if (shape.emit_front ? c > 0 : c < 0) return shape.emission;
  return RGB(0);
}

double AreaLightPdf(const Light& light, const Vec3& ref, const Vec3& p, const Vec3& n) {
  const Vec3 d = p - ref;
  const double dist2 = LengthSquared(d);
  const double cos_l = std::abs(Dot(n, d)) / std::sqrt(dist2);
  if (cos_l == 0) return 0;
  return dist2 / (cos_l * light.area);
}

bool SampleLight(const Light& light, const std::vector<Shape>& shapes, const Vec3& ref, Point2 u,
                 LightSample* out) {
  switch (light.type) {
    case LightType::kPoint:
    case LightType::kSpot: {
      const Vec3 d = light.position - ref;
      const double dist2 = LengthSquared(d);
      if (dist2 == 0) return false;
      out->distance = std::sqrt(dist2);
      out->wi = d / out->distance;
      out->p = light.position;
      out->n = Vec3();
      double falloff = 1.0;
      if (light.type == LightType::kSpot) falloff = SpotFalloff(light, -out->wi);
      if (falloff == 0) return false;
      out->radiance = light.intensity * (falloff / dist2);
      out->pdf = 1;
      out->delta = true;
      return true;
    }
    case LightType::kDirectional: {
      out->wi = -light.direction;
      out->distance = kInf;
      out->p = ref + out->wi * 1e30;
      out->n = light.direction;
      out->radiance = light.irradiance;
      out->pdf = 1;
      out->delta = true;
      return true;
    }
    case LightType::kArea: {
      const Shape& shape = shapes[size_t(light.shape)];
      Vec3 p, n;
      SampleShapeArea(shape, light.triangle_cdf, u, &p, &n);
      const Vec3 d = p - ref;
      const double dist2 = LengthSquared(d);
      if (dist2 == 0) return false;
      out->distance = std::sqrt(dist2);
      out->wi = d / out->distance;
      out->p = p;
      out->n = n;
      out->radiance = AreaLightEmitted(shape, n, -out->wi);
      if (out->radiance.IsBlack()) return false;
      out->pdf = AreaLightPdf(light, ref, p, n);
      out->delta = false;
      return out->pdf > 0;
    }
  }
  return false;
}

bool SampleLightEmission(const Light& light, const std::vector<Shape>& shapes, const Vec3& scene_center,
                         double scene_radius, Point2 u_pos, Point2 u_dir, LightEmission* out) {
  switch (light.type) {
    case LightType::kPoint: {
      out->p = light.position;
      out->n = Vec3();
      out->d = SampleUniformSphere(u_dir);
      out->pdf_pos = 1;
      out->pdf_dir = UniformSpherePdf();
      out->beta = light.intensity / out->pdf_dir;
      return true;
    }
    case LightType::kSpot: {
      // Directions uniform inside the cone; the falloff is in the weight.
      const Vec3 local = SampleUniformCone(u_dir, light.cos_total_width);
      out->p = light.position;
      out->n = Vec3();
      out->d = Frame(light.direction).ToWorld(local);
      out->pdf_pos = 1;
      out->pdf_dir = UniformConePdf(light.cos_total_width);
      out->beta = light.intensity * (SpotFalloff(light, out->d) / out->pdf_dir);
      return !out->beta.IsBlack();
    }
    case LightType::kDirectional: {
      // Parallel rays through a disk that covers the scene, upstream of it.
      const double r = std::max(scene_radius, 1e-6);
      const Point2 disk = SampleConcentricDisk(u_pos);
      const Frame f(light.direction);
      out->p = scene_center + (f.s * disk.x + f.t * disk.y) * r - light.direction * r;
      out->n = Vec3();
      out->d = light.direction;
      out->pdf_pos = 1.0 / (kPi * r * r);
      out->pdf_dir = 1;
      out->beta = light.irradiance / out->pdf_pos;
      return true;
    }
    case LightType::kArea: {
      const Shape& shape = shapes[size_t(light.shape)];
      Vec3 p, n;
      SampleShapeArea(shape, light.triangle_cdf, u_pos, &p, &n);
      const Vec3 side = shape.emit_front ? n : -n;
      const Vec3 local = SampleCosineHemisphere(u_dir);
      if (local.z <= 0) return false;
      out->p = p;
      out->n = side;
      out->d = Frame(side).ToWorld(local);
      out->pdf_pos = 1.0 / light.area;
      out->pdf_dir = CosineHemispherePdf(local.z);
      out->beta = shape.emission * (local.z / (out->pdf_pos * out->pdf_dir));  // = Le pi A
      return true;
    }
  }
  return false;
}

}  // namespace haze
