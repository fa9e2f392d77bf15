#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>

#include "sweep.hpp"

namespace {
int g_sweeps = 2000;
std::uint64_t g_seed = 20051;
}  // namespace

namespace libfit::test {
int Sweeps() { return g_sweeps; }
std::uint64_t Seed() { return g_seed; }
}  // namespace libfit::test

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--sweeps=", 9) == 0) g_sweeps = std::atoi(argv[i] + 9);
    if (std::strncmp(argv[i], "--seed=", 7) == 0) g_seed = std::strtoull(argv[i] + 7, nullptr, 10);
  }
  return RUN_ALL_TESTS();
}
