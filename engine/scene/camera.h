// Cameras: perspective (pinhole) and orthographic, and the flux meter: a
// rectangle framed like an orthographic view that measures the irradiance
// on its face (power per unit area crossing it toward the face), which the
// light tracer splats into (tests of total reflectance and transmittance).
// Pixel (0, 0) is the top-left.
#pragma once

#include "engine/core/frame.h"
#include "engine/core/math.h"
#include "engine/scene/ray.h"

namespace haze {

struct Camera {
  enum class Type { kPerspective, kOrthographic, kFluxMeter };
  Type type = Type::kPerspective;
  Vec3 eye{0, 0, 5}, target{0, 0, 0}, up{0, 1, 0};
  double fov_degrees = 40;      // perspective: full opening angle along fov_axis
  bool fov_horizontal = false;  // false: fov is vertical
  double ortho_width = 2;       // orthographic, flux meter: horizontal extent, scene units
  int width = 256, height = 256;

  // Derived by Finalize().
  Frame frame;                    // n = view direction, s = right, t = up in image
  double half_w = 0, half_h = 0;  // image plane half extents at distance 1 (or ortho half size)

  void Finalize();
  /// Primary ray through image position (x, y) in pixels (continuous, y down).
  Ray GenerateRay(double x, double y) const;

  /// How a scene point x reaches the camera (light tracing, BDPT t = 1).
  struct Connection {
    Vec3 wi;              // unit direction from x toward the camera
    double distance = 0;  // from x to the eye (perspective) or the image plane (orthographic)
    int pixel = -1;       // y * width + x of the pixel it lands in
    // Pixel measurement of a unit-throughput particle at x scattering toward
    // the camera, per unit |cos| at x: W_j G / (pdf of the camera vertex).
    // Perspective: N / (A cos^3 theta d^2); orthographic: N / A, with A the
    // image-plane area (at distance 1 for perspective) and N the pixel count.
    double importance = 0;
  };
  /// False when x projects outside the image or lies behind the camera.
  bool Connect(const Vec3& x, Connection* out) const;

  /// Flux meter: where the ray o + t d, 0 < t < t_end, crosses the meter
  /// rectangle travelling toward its face (Dot(d, frame.n) < 0; the face
  /// looks along frame.n, toward `target`): the pixel it crosses (-1: none)
  /// and t there. A particle of power P crossing adds P * MeterImportance().
  struct MeterCrossing {
    int pixel = -1;
    double t = 0;
  };
  MeterCrossing CrossMeter(const Vec3& o, const Vec3& d, double t_end) const;
  /// Pixels per unit area of the meter rectangle: power -> irradiance.
  double MeterImportance() const { return double(width) * double(height) / (4.0 * half_w * half_h); }

 private:
  /// The pixel at image-plane position (sx, sy) in [-1, 1) x (-1, 1], or -1.
  int PixelAt(double sx, double sy) const;
};

}  // namespace haze
