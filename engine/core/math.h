// Small vector math used everywhere: Vec3 (double), Point2, constants.
// Double precision throughout the engine: dense media take thousands of
// events per path, and the cost over float is negligible on scalar code.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace haze {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kInvPi = 1.0 / kPi;
inline constexpr double kInv4Pi = 1.0 / (4.0 * kPi);
inline constexpr double kInf = std::numeric_limits<double>::infinity();

struct Vec3 {
  double x = 0, y = 0, z = 0;

  constexpr Vec3() = default;
  constexpr Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}

  constexpr double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  double& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }

  constexpr Vec3 operator+(const Vec3& o) const { return {x + o.x, y + o.y, z + o.z}; }
  constexpr Vec3 operator-(const Vec3& o) const { return {x - o.x, y - o.y, z - o.z}; }
  constexpr Vec3 operator-() const { return {-x, -y, -z}; }
  constexpr Vec3 operator*(double s) const { return {x * s, y * s, z * s}; }
  constexpr Vec3 operator/(double s) const { return {x / s, y / s, z / s}; }
  Vec3& operator+=(const Vec3& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
  Vec3& operator-=(const Vec3& o) {
    x -= o.x;
    y -= o.y;
    z -= o.z;
    return *this;
  }
  Vec3& operator*=(double s) {
    x *= s;
    y *= s;
    z *= s;
    return *this;
  }
  constexpr bool operator==(const Vec3& o) const { return x == o.x && y == o.y && z == o.z; }
};

constexpr Vec3 operator*(double s, const Vec3& v) { return v * s; }
constexpr double Dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double LengthSquared(const Vec3& v) { return Dot(v, v); }
inline double Length(const Vec3& v) { return std::sqrt(Dot(v, v)); }
inline Vec3 Normalize(const Vec3& v) { return v * (1.0 / Length(v)); }
inline Vec3 Min(const Vec3& a, const Vec3& b) {
  return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)};
}
inline Vec3 Max(const Vec3& a, const Vec3& b) {
  return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)};
}
inline bool IsZero(const Vec3& v) { return v.x == 0 && v.y == 0 && v.z == 0; }
inline bool IsFinite(const Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
/// Mirror reflection of w about n (both pointing away from the surface).
inline Vec3 Reflect(const Vec3& w, const Vec3& n) { return 2.0 * Dot(w, n) * n - w; }
/// n flipped to the hemisphere of v.
inline Vec3 FaceForward(const Vec3& n, const Vec3& v) { return Dot(n, v) < 0 ? -n : n; }

struct Point2 {
  double x = 0, y = 0;
};

template <typename T>
constexpr T Clamp(T v, T lo, T hi) {
  return v < lo ? lo : (v > hi ? hi : v);
}
constexpr double Sqr(double v) { return v * v; }
inline double SafeSqrt(double v) { return std::sqrt(std::max(0.0, v)); }
inline double SafeAcos(double v) { return std::acos(Clamp(v, -1.0, 1.0)); }

/// Axis-aligned box.
struct Bounds3 {
  Vec3 lo{kInf, kInf, kInf};
  Vec3 hi{-kInf, -kInf, -kInf};
  void Extend(const Vec3& p) {
    lo = Min(lo, p);
    hi = Max(hi, p);
  }
  void Extend(const Bounds3& b) {
    lo = Min(lo, b.lo);
    hi = Max(hi, b.hi);
  }
  bool Empty() const { return lo.x > hi.x; }
  Vec3 Diagonal() const { return hi - lo; }
};

}  // namespace haze
