// The shared secret's key file, proofs and nonces on OpenSSL's libcrypto.
#include "auth/shared_secret.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <openssl/rand.h>

namespace tessera::auth {

bool SharedSecret::load(const std::string& path, std::string& error) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    error = path + ": cannot read the secret: " + std::strerror(errno);
    return false;
  }
  if (!S_ISREG(st.st_mode)) {
    error = path + ": the secret must be a regular file";
    return false;
  }
  if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    error = path + ": readable by its group or others (mode " + mode + "); chmod 600 it";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = path + ": cannot read the secret";
    return false;
  }
  key_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  if (key_.size() < kMinKeyBytes) {
    error = path + ": the secret is " + std::to_string(key_.size()) + " bytes; at least " +
            std::to_string(kMinKeyBytes) + " are needed (e.g. openssl rand -hex 32 > " + path + ")";
    key_.clear();
    return false;
  }
  return true;
}

Proof SharedSecret::mac(const char* label, std::uint32_t tile, const Nonce& client_nonce,
                        const Nonce& tile_nonce) const {
  std::vector<std::uint8_t> message(label, label + std::strlen(label) + 1);  // the label and its terminating 0
  for (int i = 0; i < 4; ++i) message.push_back(static_cast<std::uint8_t>(tile >> (8 * i)));
  message.insert(message.end(), client_nonce.begin(), client_nonce.end());
  message.insert(message.end(), tile_nonce.begin(), tile_nonce.end());
  Proof proof{};
  unsigned int length = 0;
  if (!HMAC(EVP_sha256(), key_.data(), static_cast<int>(key_.size()), message.data(), message.size(), proof.data(),
            &length) ||
      length != proof.size()) {
    throw std::runtime_error("HMAC-SHA256 failed");
  }
  return proof;
}

Proof SharedSecret::tileProof(std::uint32_t tile, const Nonce& client_nonce, const Nonce& tile_nonce) const {
  return mac("tessera tile", tile, client_nonce, tile_nonce);
}

Proof SharedSecret::clientProof(std::uint32_t tile, const Nonce& client_nonce, const Nonce& tile_nonce) const {
  return mac("tessera client", tile, client_nonce, tile_nonce);
}

Nonce freshNonce() {
  Nonce n{};
  if (RAND_bytes(n.data(), static_cast<int>(n.size())) != 1) throw std::runtime_error("no random bytes for a nonce");
  return n;
}

bool sameProof(const Proof& a, const Proof& b) { return CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0; }

}  // namespace tessera::auth
