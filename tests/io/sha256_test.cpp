// The offline SHA-256 (libcrypto, libfit/io/sha256.hpp) and the runtime's own
// (libfit/runtime/sha256.hpp) give the same digests: one-shot and fed in
// random chunks, over random lengths around the 64-byte block edges.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>

#include "libfit/io/sha256.hpp"
#include "libfit/runtime/sha256.hpp"
#include "sweep.hpp"

namespace libfit::io {
namespace {

TEST(Sha256, FipsVector) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(Sha256, AgreesWithTheRuntimeHash) {
  std::mt19937_64 rng(test::Seed());
  const int n = std::max(1, test::Sweeps() / 4);
  for (int i = 0; i < n; ++i) {
    const int len = i < 200 ? i : std::uniform_int_distribution<int>(0, 5000)(rng);
    std::string msg(static_cast<std::size_t>(len), '\0');
    for (auto& c : msg) c = static_cast<char>(rng());
    const std::string want = runtime::Sha256Hex(msg);
    ASSERT_EQ(Sha256Hex(msg), want) << "length " << len;
    Sha256 h;
    for (std::size_t at = 0; at < msg.size();) {
      const std::size_t k = std::min<std::size_t>(msg.size() - at, std::uniform_int_distribution<int>(0, 130)(rng));
      h.Update(msg.data() + at, k);
      at += k;
    }
    ASSERT_EQ(h.FinalHex(), want) << "length " << len << " in chunks";
    h.Update(msg);  // reusable after FinalHex
    ASSERT_EQ(h.FinalHex(), want);
  }
}

}  // namespace
}  // namespace libfit::io
