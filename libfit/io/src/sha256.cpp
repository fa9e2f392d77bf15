#include "libfit/io/sha256.hpp"

#include <openssl/evp.h>

#include <stdexcept>

#include "libfit/runtime/sha256.hpp"  // ToHex: one hex encoder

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
  runtime::Sha256::Digest d{};
  unsigned int len = 0;
  if (EVP_DigestFinal_ex(ctx_->md, d.data(), &len) != 1 || len != d.size())
    throw std::runtime_error("SHA-256: libcrypto final failed");
  Init(ctx_->md);
  return runtime::ToHex(d);
}

std::string Sha256Hex(std::string_view bytes) {
  Sha256 s;
  s.Update(bytes);
  return s.FinalHex();
}

}  // namespace libfit::io
