// Seeded random sweeps (Ruckig style): the count comes from argv.
#pragma once

#include <cstdint>

namespace libfit::test {
// Number of random cases per sweep: --sweeps=N (default 2000).
int Sweeps();
// Base seed: --seed=S (default 20051).
std::uint64_t Seed();
}  // namespace libfit::test
