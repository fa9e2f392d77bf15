// SHA-256 against the FIPS 180-2 / NIST example vectors; incremental
// feeding in random chunk sizes must give the one-shot digest.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <string>

#include "libfit/runtime/sha256.hpp"
#include "sweep.hpp"

namespace libfit::runtime {
namespace {

TEST(Sha256, FipsVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjklmnopqklmnopqrlmnopqrsmnopqrstnopqrstu"),
            "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, AllByteValues) {
  std::string s;
  for (int r = 0; r < 3; ++r)
    for (int b = 0; b < 256; ++b) s.push_back(static_cast<char>(b));
  // Python: hashlib.sha256(bytes(range(256))*3).hexdigest()
  EXPECT_EQ(Sha256Hex(s), "f3a25aa93aa2fbba28d79260535bbd6a5eb0fc1c24a8b0f04e12b484c1dfe363");
}

TEST(Sha256, IncrementalEqualsOneShot) {
  std::mt19937_64 rng(test::Seed());
  const int n = std::max(1, test::Sweeps() / 10);
  for (int i = 0; i < n; ++i) {
    std::string msg(std::uniform_int_distribution<int>(0, 600)(rng), '\0');
    for (auto& c : msg) c = static_cast<char>(rng());
    Sha256 h;
    std::size_t pos = 0;
    while (pos < msg.size()) {
      const std::size_t take = std::min<std::size_t>(msg.size() - pos, std::uniform_int_distribution<int>(0, 130)(rng));
      h.Update(msg.data() + pos, take);
      pos += take;
    }
    ASSERT_EQ(ToHex(h.Final()), Sha256Hex(msg)) << "case " << i;
  }
}

TEST(Sha256, File) {
  const std::string path = std::string(LIBFIT_BINARY_DIR) + "/sha256_test_file.bin";
  { std::ofstream(path, std::ios::binary) << "abc"; }
  std::string hex, err;
  ASSERT_TRUE(Sha256File(path, &hex, &err)) << err;
  EXPECT_EQ(hex, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  std::remove(path.c_str());
  EXPECT_FALSE(Sha256File(path, &hex, &err));
  EXPECT_NE(err.find("cannot open"), std::string::npos) << err;
}

}  // namespace
}  // namespace libfit::runtime
