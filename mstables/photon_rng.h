// The photon tracers' random stream (table_builder, halfspace_gain).
#pragma once

#include <cstdint>

namespace haze {

// The photon's own stream: SplitMix64 (Steele et al. 2014) seeded from the
// project's counter-based Philox stream of (seed, source, photon). Philox
// per draw cost a quarter of the tracer's instructions; the seed keeps every
// photon's sequence fixed whatever thread traces it.
class PhotonRng {
 public:
  explicit PhotonRng(uint64_t seed) : state_(seed) {}
  double Uniform() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return double(z >> 11) * 0x1.0p-53;
  }

 private:
  uint64_t state_;
};

}  // namespace haze
