// Deterministic random numbers for the simulator: std::mt19937_64 (its output
// sequence is fixed by the C++ standard) with our own uniform and normal
// transforms, so a seed gives the same log with every standard library.
#pragma once

#include <cstdint>
#include <random>

namespace libfit::sim {

class Rng {
 public:
  // Independent streams per purpose (noise, beam breaks, ...) from one seed, so
  // changing one effect's parameters does not change the others' draws.
  Rng(std::uint64_t seed, std::uint64_t stream);

  std::uint64_t Bits() { return engine_(); }
  double Uniform();                       // [0, 1), 53 random bits
  double Uniform(double lo, double hi);   // [lo, hi)
  double Normal();                        // N(0, 1), Box-Muller (both values used)
  // Exponential with the given mean (> 0).
  double Exponential(double mean);
  // A unit vector, uniform on the sphere.
  void UnitVector(double v[3]);

 private:
  std::mt19937_64 engine_;
  bool have_spare_ = false;
  double spare_ = 0.0;
};

// SplitMix64 finaliser: well-mixed 64-bit hash used to derive stream seeds.
std::uint64_t Mix64(std::uint64_t x) noexcept;

}  // namespace libfit::sim
