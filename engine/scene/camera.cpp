#include "engine/scene/camera.h"

#include <algorithm>

namespace haze {

void Camera::Finalize() {
  frame.n = Normalize(target - eye);
  frame.s = Normalize(Cross(frame.n, up));  // right
  frame.t = Cross(frame.s, frame.n);        // up in the image
  const double aspect = double(width) / double(height);
  if (type == Type::kPerspective) {
    const double half = std::tan(0.5 * fov_degrees * kPi / 180.0);
    if (fov_horizontal) {
      half_w = half;
      half_h = half / aspect;
    } else {
      half_h = half;
      half_w = half * aspect;
    }
  } else {
    half_w = 0.5 * ortho_width;
    half_h = half_w / aspect;
  }
}

Ray Camera::GenerateRay(double x, double y) const {
  // Image position in [-1, 1]^2, +y up.
  const double sx = 2.0 * x / width - 1.0;
  const double sy = 1.0 - 2.0 * y / height;
  Ray ray;
  if (type == Type::kPerspective) {
    ray.o = eye;
    ray.d = Normalize(frame.n + frame.s * (sx * half_w) + frame.t * (sy * half_h));
  } else {  // a flux meter's "ray" is its orthographic view: only the light tracer measures it
    ray.o = eye + frame.s * (sx * half_w) + frame.t * (sy * half_h);
    ray.d = frame.n;
  }
  return ray;
}

int Camera::PixelAt(double sx, double sy) const {
  if (sx < -1 || sx >= 1 || sy <= -1 || sy > 1) return -1;
  const int px = std::min(width - 1, int((sx + 1.0) * 0.5 * width));
  const int py = std::min(height - 1, int((1.0 - sy) * 0.5 * height));
  return py * width + px;
}

Camera::MeterCrossing Camera::CrossMeter(const Vec3& o, const Vec3& d, double t_end) const {
  const double toward_face = Dot(d, frame.n);
  if (!(toward_face < 0)) return {};
  const double t = Dot(eye - o, frame.n) / toward_face;
  if (!(t > 0 && t < t_end)) return {};
  const Vec3 local = frame.ToLocal(o + d * t - eye);
  return {PixelAt(local.x / half_w, local.y / half_h), t};
}

bool Camera::Connect(const Vec3& x, Connection* out) const {
  const Vec3 local = frame.ToLocal(x - eye);  // (right, up, forward)
  if (local.z <= 0) return false;
  double sx, sy;
  const double area = 4.0 * half_w * half_h;
  const double pixels = double(width) * double(height);
  if (type == Type::kPerspective) {
    sx = local.x / (local.z * half_w);
    sy = local.y / (local.z * half_h);
    const double dist = Length(local);
    const double cos_theta = local.z / dist;
    out->wi = (eye - x) / dist;
    out->distance = dist;
    out->importance = pixels / (area * cos_theta * cos_theta * cos_theta * dist * dist);
  } else {
    sx = local.x / half_w;
    sy = local.y / half_h;
    out->wi = -frame.n;
    out->distance = local.z;
    out->importance = pixels / area;
  }
  out->pixel = PixelAt(sx, sy);
  return out->pixel >= 0;
}

}  // namespace haze
