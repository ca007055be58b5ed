// splitmix64 (Steele, Lea and Flood 2014): a small generator whose draws are the same on every
// platform, for the calibration bootstraps.
#ifndef RTTLOC_CORE_SPLIT_MIX64_H_
#define RTTLOC_CORE_SPLIT_MIX64_H_

#include <cstdint>

namespace rttloc::core {

class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed * 0x9e3779b97f4a7c15ull + 1) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }

 private:
  uint64_t state_;
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SPLIT_MIX64_H_
