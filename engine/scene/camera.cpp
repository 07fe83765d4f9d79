#include "engine/scene/camera.h"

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
  } else {
    ray.o = eye + frame.s * (sx * half_w) + frame.t * (sy * half_h);
    ray.d = frame.n;
  }
  return ray;
}

}  // namespace haze
