// SHA-256 (FIPS 180-4), standard library only. Used for the integrity
// checksum of compensation files and for input-file hashes in provenance.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace libfit::runtime {

class Sha256 {
 public:
  using Digest = std::array<std::uint8_t, 32>;

  Sha256() noexcept { Reset(); }
  void Reset() noexcept;
  // Feeds bytes; may be called any number of times.
  void Update(const void* data, std::size_t size) noexcept;
  void Update(std::string_view bytes) noexcept { Update(bytes.data(), bytes.size()); }
  // Pads and returns the digest; the object is Reset() afterwards.
  Digest Final() noexcept;

 private:
  void Block(const std::uint8_t* p) noexcept;
  std::array<std::uint32_t, 8> h_{};
  std::array<std::uint8_t, 64> buf_{};
  std::size_t buf_len_ = 0;
  std::uint64_t total_bytes_ = 0;
};

// Lower-case hex of a digest (64 characters).
std::string ToHex(const Sha256::Digest& digest);
// Lower-case hex SHA-256 of bytes.
std::string Sha256Hex(std::string_view bytes);
// Lower-case hex SHA-256 of a file's bytes; returns false (and sets *error,
// if given) when it cannot be read.
bool Sha256File(const std::string& path, std::string* hex, std::string* error = nullptr);

}  // namespace libfit::runtime
