#include "libfit/sim/random.hpp"

#include <cmath>
#include <numbers>

namespace libfit::sim {

std::uint64_t Mix64(std::uint64_t x) noexcept {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

Rng::Rng(std::uint64_t seed, std::uint64_t stream) : engine_(Mix64(Mix64(seed) ^ Mix64(stream + 0x51ed270b2c2f1ULL))) {}

double Rng::Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

double Rng::Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }

double Rng::Normal() {
  if (have_spare_) {
    have_spare_ = false;
    return spare_;
  }
  double u1 = Uniform();
  while (u1 <= 0.0) u1 = Uniform();
  const double u2 = Uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double a = 2.0 * std::numbers::pi * u2;
  spare_ = r * std::sin(a);
  have_spare_ = true;
  return r * std::cos(a);
}

double Rng::Exponential(double mean) {
  double u = Uniform();
  while (u <= 0.0) u = Uniform();
  return -mean * std::log(u);
}

void Rng::UnitVector(double v[3]) {
  for (;;) {
    const double a = Normal(), b = Normal(), c = Normal();
    const double n = std::sqrt(a * a + b * b + c * c);
    if (n > 1e-9) {
      v[0] = a / n;
      v[1] = b / n;
      v[2] = c / n;
      return;
    }
  }
}

}  // namespace libfit::sim
