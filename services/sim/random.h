// Deterministic randomness for the studio: the same seed gives the same numbers on every
// machine and standard library. std::mt19937_64 is specified bit for bit; the distributions of
// <random> are not, so the ones used here are written out.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace mocap::sim {

// SplitMix64 finaliser: mixes a seed with a purpose tag and an index into a generator seed, so
// that streams for different purposes never overlap.
inline uint64_t MixSeed(uint64_t seed, uint64_t purpose, uint64_t index = 0) {
  uint64_t z = seed * 0x9E3779B97F4A7C15ull + purpose * 0xBF58476D1CE4E5B9ull +
               index * 0x94D049BB133111EBull + 0x632BE59BD9B4E5ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  // Uniform in [0, 1).
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [lo, hi].
  int Int(int lo, int hi) {
    return lo + static_cast<int>(Uniform() * (hi - lo + 1));
  }
  bool Bernoulli(double p) { return Uniform() < p; }
  // Standard normal (Box–Muller, both values used).
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u = Uniform();
    while (u <= 0) u = Uniform();
    const double v = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u));
    spare_ = r * std::sin(2 * M_PI * v);
    has_spare_ = true;
    return r * std::cos(2 * M_PI * v);
  }
  double Normal(double sigma) { return sigma * Normal(); }
  // Poisson-distributed count with mean `mean` (inversion; small means only).
  int Poisson(double mean) {
    if (mean <= 0) return 0;
    if (mean > 30) {
      const double x = std::round(mean + std::sqrt(mean) * Normal());
      return x < 0 ? 0 : static_cast<int>(x);
    }
    const double limit = std::exp(-mean);
    double p = Uniform();
    int k = 0;
    while (p > limit) {
      p *= Uniform();
      ++k;
    }
    return k;
  }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0;
};

// Purposes for MixSeed.
enum SeedPurpose : uint64_t {
  kSeedBody = 1,
  kSeedMarkers,
  kSeedWobble,
  kSeedMotion,
  kSeedRig,
  kSeedNoise,
  kSeedOcclusion,
  kSeedGhosts,
  kSeedShuffle,
  kSeedBlobs,
  kSeedImage,
};

}  // namespace mocap::sim
