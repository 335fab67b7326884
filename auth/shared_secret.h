// Who may join a wall (tessera-client and tessera-server --secret FILE):
// both ends hold the same key, and each proves it to the other over a fresh
// challenge before any camera or picture crosses the link. A connection that
// cannot prove it is refused with its reason logged; the rest of the wall
// goes on.
//
// The handshake (common/protocol.h): the tile sends kHello; the client
// answers kChallenge with a fresh nonce Nc; the tile answers kTileProof with
// its own fresh nonce Nt and HMAC-SHA256(key, "tessera tile" || tile || Nc
// || Nt); the client checks it, then sends kClientProof, HMAC-SHA256(key,
// "tessera client" || tile || Nc || Nt), and kWelcome; the tile checks that
// before it takes a camera. Each side's proof covers the nonce the other
// side just chose, so a recorded handshake proves nothing when replayed; the
// two labels keep one side's proof from serving as the other's. The key
// never crosses the link. The link itself is not encrypted: the secret
// decides who drives and who draws the wall, not who may watch.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace tessera::auth {

constexpr std::size_t kNonceBytes = 32;
constexpr std::size_t kProofBytes = 32;
// The shortest key accepted: 128 bits.
constexpr std::size_t kMinKeyBytes = 16;

using Nonce = std::array<std::uint8_t, kNonceBytes>;
using Proof = std::array<std::uint8_t, kProofBytes>;

class SharedSecret {
 public:
  // Reads the key file: a regular file with no permission for its group or
  // others (as ssh asks of a private key), of at least kMinKeyBytes bytes
  // (its bytes as they are, e.g. `openssl rand -hex 32`). False with `error`
  // naming the file and what is wrong, e.g. "wall.key: readable by its
  // group or others (mode 0644); chmod 600 it".
  bool load(const std::string& path, std::string& error);
  bool loaded() const { return !key_.empty(); }

  Proof tileProof(std::uint32_t tile, const Nonce& client_nonce, const Nonce& tile_nonce) const;
  Proof clientProof(std::uint32_t tile, const Nonce& client_nonce, const Nonce& tile_nonce) const;

 private:
  Proof mac(const char* label, std::uint32_t tile, const Nonce& client_nonce, const Nonce& tile_nonce) const;

  std::vector<std::uint8_t> key_;
};

// A nonce from the system's cryptographic random source.
Nonce freshNonce();

// Whether two proofs are equal, in time that does not depend on where they differ.
bool sameProof(const Proof& a, const Proof& b);

}  // namespace tessera::auth
