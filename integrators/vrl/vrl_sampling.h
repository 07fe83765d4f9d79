// Distance sampling on lines for virtual ray lights (Novak et al. 2012,
// "Virtual ray lights for rendering scenes with participating media", sec. 4):
// the joint sampling of a point on a VRL and a point on a camera-ray segment,
// plus the free-flight style distance sampling the camera side uses for
// single scattering. Header-only and allocation-free; every sampler has a
// chi-square test in tests/stat/vrl_sampling_test.cpp.
//
// Degenerate configurations never produce NaN or unbounded densities:
// distances to a line are clamped below by a tiny h_min (the sampled pdf is
// the one evaluated, so the estimate stays unbiased), and near-parallel lines
// fall back to uniform sampling on the VRL.
#pragma once

#include <cmath>

#include "engine/core/math.h"

namespace haze {

/// Smallest distance between lines the samplers resolve: 1e-9 of the scale
/// of the configuration (below it a line is treated as passing at h_min).
inline double LineDistanceFloor(const Vec3& a, const Vec3& b, double length_scale) {
  const double s = std::max({std::abs(a.x), std::abs(a.y), std::abs(a.z), std::abs(b.x), std::abs(b.y),
                             std::abs(b.z), std::isfinite(length_scale) ? length_scale : 0.0});
  return 1e-9 * (1.0 + s);
}

/// Equiangular sampling (Kulla & Fajardo 2012) of t in [t0, t1] on the line
/// o + t d (unit d; t1 may be infinite) about a point c: pdf proportional to
/// 1 / (h^2 + (t - t_c)^2), h the distance of c from the line.
class EquiangularSampler {
 public:
  EquiangularSampler(const Vec3& o, const Vec3& d, double t0, double t1, const Vec3& c) {
    const Vec3 oc = c - o;
    tc_ = Dot(oc, d);
    h_ = Length(oc - d * tc_);
    h_ = std::max(h_, LineDistanceFloor(o, c, std::isfinite(t1) ? t1 - t0 : 0.0));
    theta0_ = std::atan2(t0 - tc_, h_);
    theta1_ = std::atan2(t1 - tc_, h_);  // atan2(inf, h) = pi / 2
    t0_ = t0;
    t1_ = t1;
  }
  bool valid() const { return theta1_ - theta0_ > 1e-12; }
  double Sample(double u) const {
    const double theta = theta0_ + u * (theta1_ - theta0_);
    return Clamp(tc_ + h_ * std::tan(theta), t0_, t1_);
  }
  double Pdf(double t) const {
    if (!(t >= t0_ && t <= t1_)) return 0;
    const double dt = t - tc_;
    return h_ / ((theta1_ - theta0_) * (h_ * h_ + dt * dt));
  }
  double foot() const { return tc_; }  // parameter of c's foot on the line
  double distance() const { return h_; }
  double theta0() const { return theta0_; }
  double theta1() const { return theta1_; }
  double t0() const { return t0_; }
  double t1() const { return t1_; }

 private:
  double tc_ = 0, h_ = 1, theta0_ = 0, theta1_ = 0, t0_ = 0, t1_ = 0;
};

/// Equiangular sampling whose angle theta (t = t_c + h tan theta) is drawn
/// in proportion to a weight of theta instead of uniformly: for VRLs in
/// anisotropic media, the product of the two phase functions, which along
/// the camera line depends on theta alone. The weight is tabulated at
/// kBins bin midpoints (a piecewise-constant density in theta; the weight is
/// called with sin theta and cos theta, in bin order) and mixed
/// with kUniform of the uniform density, so f / pdf stays within
/// 1 / kUniform of plain equiangular sampling's wherever the table is coarse.
class WeightedEquiangularSampler {
 public:
  static constexpr int kBins = 16;
  static constexpr double kUniform = 0.1;

  template <typename Weight>
  WeightedEquiangularSampler(const EquiangularSampler& base, Weight&& weight)
      : tc_(base.foot()), h_(base.distance()), theta0_(base.theta0()), t0_(base.t0()), t1_(base.t1()) {
    width_ = (base.theta1() - base.theta0()) / kBins;
    double total = 0;
    double w[kBins];
    // sin and cos of the bin midpoints by rotation: two sincos in all.
    double sin_t = std::sin(theta0_ + 0.5 * width_), cos_t = std::cos(theta0_ + 0.5 * width_);
    const double sin_w = std::sin(width_), cos_w = std::cos(width_);
    for (int i = 0; i < kBins; ++i) {
      w[i] = std::max(0.0, weight(sin_t, cos_t));
      total += w[i];
      const double next_sin = sin_t * cos_w + cos_t * sin_w;
      cos_t = cos_t * cos_w - sin_t * sin_w;
      sin_t = next_sin;
    }
    const bool weighted = total > 0 && std::isfinite(total);  // else plain equiangular
    double cdf = 0;
    for (int i = 0; i < kBins; ++i) {
      const double p = weighted ? (1 - kUniform) * w[i] / total + kUniform / kBins : 1.0 / kBins;
      prob_[i] = p;
      cdf_[i] = cdf;
      cdf += p;
    }
  }
  double Sample(double u) const {
    int i = kBins - 1;
    while (i > 0 && u < cdf_[i]) --i;
    const double x = Clamp((u - cdf_[i]) / prob_[i], 0.0, 1.0);
    const double theta = theta0_ + (i + x) * width_;
    return Clamp(tc_ + h_ * std::tan(theta), t0_, t1_);
  }
  /// Density in t: the bin's density in theta times d theta / d t.
  double Pdf(double t) const {
    if (!(t >= t0_ && t <= t1_)) return 0;
    const double dt = t - tc_;
    const int i = std::min(kBins - 1, std::max(0, int((std::atan2(dt, h_) - theta0_) / width_)));
    return prob_[i] / width_ * h_ / (h_ * h_ + dt * dt);
  }

 private:
  double tc_, h_, theta0_, t0_, t1_, width_ = 0;
  double prob_[kBins], cdf_[kBins];
};

/// A point on the VRL p + v w (unit w, v in [0, length]) for a camera line
/// o + u d (Novak et al. 2012, eq. 10-11): the marginal of equiangular
/// sampling over the whole camera line is proportional to 1 / h(v), h(v) the
/// distance of the VRL point from the camera line,
///   h(v)^2 = h0^2 + sin^2(theta) (v - v0)^2,
/// v0 the closest approach and theta the angle between the lines. Its
/// inverse CDF is the sinh warp v = v0 + h0 / sin(theta) sinh(x), x uniform in
/// [asinh(-v0 sin / h0), asinh((length - v0) sin / h0)]. Nearly parallel
/// lines (the warp would be flat) sample v uniformly.
class VrlPointSampler {
 public:
  VrlPointSampler(const Vec3& o, const Vec3& d, const Vec3& p, const Vec3& w, double length)
      : length_(length) {
    // Components perpendicular to the camera line.
    const Vec3 op = p - o;
    const Vec3 dp = op - d * Dot(op, d);
    const Vec3 wp = w - d * Dot(w, d);
    const double sin2 = LengthSquared(wp);
    if (sin2 < 1e-12 || !(length > 0)) return;  // uniform (near parallel, or degenerate)
    sin_ = std::sqrt(sin2);
    v0_ = -Dot(dp, wp) / sin2;
    h0_ = std::max(Length(dp + wp * v0_), LineDistanceFloor(o, p, length));
    const double k = sin_ / h0_;
    a0_ = std::asinh(-v0_ * k);
    a1_ = std::asinh((length - v0_) * k);
    if (!(a1_ - a0_ > 1e-12)) sin_ = 0;  // warp range collapsed: uniform
  }
  bool uniform() const { return sin_ == 0; }
  double Sample(double u) const {
    if (uniform()) return u * length_;
    const double x = a0_ + u * (a1_ - a0_);
    return Clamp(v0_ + h0_ / sin_ * std::sinh(x), 0.0, length_);
  }
  double Pdf(double v) const {
    if (!(v >= 0 && v <= length_)) return 0;
    if (uniform()) return 1.0 / length_;
    const double dv = (v - v0_) * sin_;
    return sin_ / ((a1_ - a0_) * std::sqrt(h0_ * h0_ + dv * dv));
  }
  double closest() const { return v0_; }

 private:
  double length_ = 0, sin_ = 0, v0_ = 0, h0_ = 1, a0_ = 0, a1_ = 0;
};

/// Exponential distance sampling with rate sigma truncated to [0, tmax)
/// (tmax may be infinite): pdf sigma exp(-sigma t) / (1 - exp(-sigma tmax)).
/// Falls back to uniform when sigma is zero and tmax finite.
class TruncatedExpSampler {
 public:
  TruncatedExpSampler(double sigma, double tmax) : sigma_(sigma), tmax_(tmax) {
    if (sigma > 0) {
      norm_ = std::isfinite(tmax) ? -std::expm1(-sigma * tmax) : 1.0;  // 1 - exp(-sigma tmax)
      valid_ = norm_ > 0;
    } else {
      valid_ = std::isfinite(tmax) && tmax > 0;
    }
  }
  bool valid() const { return valid_; }
  double Sample(double u) const {
    if (!(sigma_ > 0)) return u * tmax_;
    const double t = -std::log1p(-u * norm_) / sigma_;
    return std::isfinite(tmax_) ? std::min(t, tmax_) : t;
  }
  double Pdf(double t) const {
    if (!(t >= 0 && t <= tmax_)) return 0;
    if (!(sigma_ > 0)) return 1.0 / tmax_;
    return sigma_ * std::exp(-sigma_ * t) / norm_;
  }

 private:
  double sigma_ = 0, tmax_ = 0, norm_ = 1;
  bool valid_ = false;
};

}  // namespace haze
