// SHA-256 of offline inputs (provenance hashes of logs and tracker exports)
// through OpenSSL's libcrypto, about 3x the speed of the runtime's own
// standard-library SHA-256 (libfit/runtime/sha256.hpp), which a controller
// keeps so it links nothing else; the hex is that module's ToHex (one
// encoder). tests/io/sha256_test.cpp checks both agree.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <string_view>

namespace libfit::io {

class Sha256 {
 public:
  Sha256();  // throws std::runtime_error if libcrypto cannot set up a digest
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  // Feeds bytes; may be called any number of times.
  void Update(const void* data, std::size_t size);
  void Update(std::string_view bytes) { Update(bytes.data(), bytes.size()); }
  // Lower-case hex digest (64 characters); the object starts afresh afterwards.
  std::string FinalHex();

 private:
  struct Ctx;
  std::unique_ptr<Ctx> ctx_;
};

// Lower-case hex SHA-256 of bytes.
std::string Sha256Hex(std::string_view bytes);

}  // namespace libfit::io
