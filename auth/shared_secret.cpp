// The shared secret's key file, proofs and nonces on OpenSSL's libcrypto.
#include "auth/shared_secret.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <openssl/rand.h>

namespace tessera::auth {

bool SharedSecret::load(const std::string& path, std::string& error) {
  key_.clear();
  // Opened first (no link followed) and the permissions checked on what was
  // opened, so that the file read is the file checked.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) {
    error = path + ": cannot read the secret: " + std::strerror(errno);
    return false;
  }
  const auto fail = [&](const std::string& why) {
    ::close(fd);
    key_.clear();
    error = path + ": " + why;
    return false;
  };
  struct stat st {};
  if (::fstat(fd, &st) != 0) return fail(std::string("cannot read the secret: ") + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) return fail("the secret must be a regular file");
  if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    return fail(std::string("readable by its group or others (mode ") + mode + "); chmod 600 it");
  }
  constexpr std::size_t kMaxKeyBytes = 1 << 20;
  std::uint8_t buffer[4096];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return fail(std::string("cannot read the secret: ") + std::strerror(errno));
    if (n == 0) break;
    key_.insert(key_.end(), buffer, buffer + n);
    if (key_.size() > kMaxKeyBytes) return fail("the secret is larger than 1 MiB; a key file holds one key");
  }
  ::close(fd);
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
