// Homogeneous media with per-channel coefficients and a Henyey-Greenstein phase.
#pragma once

#include <cmath>
#include <string>

#include "engine/core/rgb.h"

namespace haze {

struct Medium {
  std::string name;
  RGB sigma_a;  // 1 / scene unit, after `scale`
  RGB sigma_s;
  RGB sigma_t;  // sigma_a + sigma_s
  double g = 0;

  RGB Albedo() const {
    return {sigma_t.r > 0 ? sigma_s.r / sigma_t.r : 0, sigma_t.g > 0 ? sigma_s.g / sigma_t.g : 0,
            sigma_t.b > 0 ? sigma_s.b / sigma_t.b : 0};
  }
  /// exp(-sigma_t d) per channel; exactly 1 for a channel without extinction
  /// (also at infinite distance, where 0 * inf would be NaN).
  RGB Transmittance(double distance) const {
    RGB tr;
    for (int c = 0; c < 3; ++c) tr[c] = sigma_t[c] > 0 ? std::exp(-sigma_t[c] * distance) : 1.0;
    return tr;
  }
};

}  // namespace haze
