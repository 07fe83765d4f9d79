// Linear RGB triple: radiance, throughput and per-channel medium coefficients.
#pragma once

#include <algorithm>
#include <cmath>

namespace haze {

struct RGB {
  double r = 0, g = 0, b = 0;

  constexpr RGB() = default;
  constexpr explicit RGB(double v) : r(v), g(v), b(v) {}
  constexpr RGB(double r_, double g_, double b_) : r(r_), g(g_), b(b_) {}

  constexpr double operator[](int i) const { return i == 0 ? r : (i == 1 ? g : b); }
  double& operator[](int i) { return i == 0 ? r : (i == 1 ? g : b); }

  constexpr RGB operator+(const RGB& o) const { return {r + o.r, g + o.g, b + o.b}; }
  constexpr RGB operator-(const RGB& o) const { return {r - o.r, g - o.g, b - o.b}; }
  constexpr RGB operator*(const RGB& o) const { return {r * o.r, g * o.g, b * o.b}; }
  constexpr RGB operator/(const RGB& o) const { return {r / o.r, g / o.g, b / o.b}; }
  constexpr RGB operator*(double s) const { return {r * s, g * s, b * s}; }
  constexpr RGB operator/(double s) const { return {r / s, g / s, b / s}; }
  RGB& operator+=(const RGB& o) {
    r += o.r;
    g += o.g;
    b += o.b;
    return *this;
  }
  RGB& operator*=(const RGB& o) {
    r *= o.r;
    g *= o.g;
    b *= o.b;
    return *this;
  }
  RGB& operator*=(double s) {
    r *= s;
    g *= s;
    b *= s;
    return *this;
  }
  RGB& operator/=(double s) {
    r /= s;
    g /= s;
    b /= s;
    return *this;
  }
  constexpr bool operator==(const RGB& o) const { return r == o.r && g == o.g && b == o.b; }

  constexpr double MaxComponent() const { return std::max(r, std::max(g, b)); }
  constexpr double MinComponent() const { return std::min(r, std::min(g, b)); }
  constexpr double Average() const { return (r + g + b) / 3.0; }
  constexpr bool IsBlack() const { return r == 0 && g == 0 && b == 0; }
  constexpr bool IsGray() const { return r == g && g == b; }
  bool IsFinite() const { return std::isfinite(r) && std::isfinite(g) && std::isfinite(b); }
};

constexpr RGB operator*(double s, const RGB& c) { return c * s; }
inline RGB Exp(const RGB& c) { return {std::exp(c.r), std::exp(c.g), std::exp(c.b)}; }

}  // namespace haze
