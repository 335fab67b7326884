// The sentinel the camera link and the frame collective share for "no camera
// marked for capture" (a sequence number larger than any a client sends), in
// a header of its own so that the link does not depend on MPI.
#pragma once

#include <cstdint>

namespace tessera {

constexpr std::uint64_t kNoCapture = 0x7fffffffffffffffull;

}  // namespace tessera
