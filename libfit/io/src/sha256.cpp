#include "libfit/io/sha256.hpp"

#include <openssl/evp.h>

#include <stdexcept>

namespace libfit::io {

struct Sha256::Ctx {
  EVP_MD_CTX* md = EVP_MD_CTX_new();
  ~Ctx() { EVP_MD_CTX_free(md); }
};

namespace {
void Init(EVP_MD_CTX* md) {
  if (md == nullptr || EVP_DigestInit_ex(md, EVP_sha256(), nullptr) != 1)
    throw std::runtime_error("SHA-256: libcrypto digest set-up failed");
}
}  // namespace

Sha256::Sha256() : ctx_(std::make_unique<Ctx>()) { Init(ctx_->md); }
Sha256::~Sha256() = default;

void Sha256::Update(const void* data, std::size_t size) {
  if (size > 0 && EVP_DigestUpdate(ctx_->md, data, size) != 1) throw std::runtime_error("SHA-256: libcrypto update failed");
}

std::string Sha256::FinalHex() {
  unsigned char d[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  if (EVP_DigestFinal_ex(ctx_->md, d, &len) != 1 || len != 32) throw std::runtime_error("SHA-256: libcrypto final failed");
  Init(ctx_->md);
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex(64, '0');
  for (unsigned int i = 0; i < len; ++i) {
    hex[2 * i] = kHex[d[i] >> 4];
    hex[2 * i + 1] = kHex[d[i] & 0xF];
  }
  return hex;
}

std::string Sha256Hex(std::string_view bytes) {
  Sha256 s;
  s.Update(bytes);
  return s.FinalHex();
}

}  // namespace libfit::io
