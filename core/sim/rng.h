// A small deterministic random number generator for the simulator (xoshiro256**, seeded through
// splitmix64) with the few distributions it needs. std::*_distribution is not used because its
// output differs between standard libraries, and simulated recordings must be reproducible.
#ifndef RTTLOC_CORE_SIM_RNG_H_
#define RTTLOC_CORE_SIM_RNG_H_

#include <array>
#include <cstdint>

namespace rttloc::core {

// Combines a seed with a stream label into a new, well-mixed seed.
uint64_t MixSeed(uint64_t seed, uint64_t stream);

class Rng {
 public:
  explicit Rng(uint64_t seed);

  uint64_t NextU64();
  double Uniform();  // [0, 1)
  double Uniform(double lo, double hi);
  int UniformInt(int n);  // [0, n), n > 0
  bool Bernoulli(double p);
  double Normal();  // standard normal
  double Normal(double mean, double sd) { return mean + sd * Normal(); }

 private:
  std::array<uint64_t, 4> state_{};
};

}  // namespace rttloc::core

#endif  // RTTLOC_CORE_SIM_RNG_H_
