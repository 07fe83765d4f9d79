// Counter-based random numbers (Philox-4x32-10, Salmon et al. 2011,
// "Parallel random numbers: as easy as 1, 2, 3").
//
// A stream is keyed by (job seed, global pass index, pixel or path index);
// the counter is the draw number inside the stream. Nothing depends on which
// thread draws, so the same job gives the same image for any thread count
// and any split of the pass range into shards.
#pragma once

#include <array>
#include <cstdint>

namespace haze {

namespace philox_detail {
inline constexpr uint32_t kM0 = 0xD2511F53u, kM1 = 0xCD9E8D57u;
inline constexpr uint32_t kW0 = 0x9E3779B9u, kW1 = 0xBB67AE85u;

inline void MulHiLo(uint32_t a, uint32_t b, uint32_t& hi, uint32_t& lo) {
  const uint64_t p = uint64_t(a) * uint64_t(b);
  hi = uint32_t(p >> 32);
  lo = uint32_t(p);
}
}  // namespace philox_detail

/// One Philox-4x32-10 block: 128 random bits for (counter, key).
inline std::array<uint32_t, 4> Philox4x32(std::array<uint32_t, 4> ctr, std::array<uint32_t, 2> key) {
  using namespace philox_detail;
  for (int round = 0; round < 10; ++round) {
    uint32_t hi0, lo0, hi1, lo1;
    MulHiLo(kM0, ctr[0], hi0, lo0);
    MulHiLo(kM1, ctr[2], hi1, lo1);
    ctr = {hi1 ^ ctr[1] ^ key[0], lo1, hi0 ^ ctr[3] ^ key[1], lo0};
    key[0] += kW0;
    key[1] += kW1;
  }
  return ctr;
}

/// Random stream for one (seed, pass, index) triple. Cheap to construct:
/// make one per pixel sample or per light path, on the stack.
class Rng {
 public:
  Rng(uint64_t seed, uint64_t pass, uint64_t index)
      // Counter words: draw block, index (64 bits), pass (low 32 bits). The
      // key carries the seed; the pass's high bits (beyond 4 billion passes)
      // are folded into it. Distinct (pass < 2^32, index) never share a stream.
      : key_{uint32_t(seed) ^ (uint32_t(pass >> 32) * 0x85EBCA6Bu), uint32_t(seed >> 32)},
        index_lo_(uint32_t(index)),
        index_hi_(uint32_t(index >> 32)),
        pass_lo_(uint32_t(pass)) {}

  /// Uniform double in [0, 1) with 53 random bits.
  double Uniform() {
    const uint64_t bits = NextU64();
    return double(bits >> 11) * 0x1.0p-53;
  }

  uint32_t NextU32() {
    if (buffered_ == 0) Refill();
    return block_[--buffered_];
  }

  uint64_t NextU64() {
    const uint64_t hi = NextU32();
    return (hi << 32) | NextU32();
  }

  /// Uniform integer in [0, n).
  uint32_t UniformInt(uint32_t n) { return uint32_t((uint64_t(NextU32()) * n) >> 32); }

 private:
  void Refill() {
    block_ = Philox4x32({block_counter_++, index_lo_, index_hi_, pass_lo_}, key_);
    buffered_ = 4;
  }

  std::array<uint32_t, 2> key_;
  uint32_t index_lo_, index_hi_, pass_lo_;
  uint32_t block_counter_ = 0;
  std::array<uint32_t, 4> block_{};
  int buffered_ = 0;
};

}  // namespace haze
