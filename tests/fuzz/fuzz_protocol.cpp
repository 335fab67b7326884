// Fuzz target: the wire-protocol decoder (common/protocol.h). The input is a
// byte stream as a connection would deliver it. Checked: decodeFrame() and
// FrameDecoder never read out of bounds; every accepted frame re-encodes to
// exactly the bytes it was decoded from; feeding the stream in small pieces
// gives the same messages, the same end state and the same error as feeding
// it at once; every refusal has a reason.
#include <string>
#include <vector>

#include "common/protocol.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using tessera::proto::FrameDecoder;
using tessera::proto::Message;

struct Outcome {
  std::vector<std::vector<std::uint8_t>> frames;  // re-encoded messages
  FrameDecoder::Result last = FrameDecoder::Result::kNeedMore;
  std::string error;
  std::uint64_t offset = 0;
};

void drain(FrameDecoder& d, Outcome& out, const std::uint8_t* stream) {
  for (;;) {
    Message m;
    const std::uint64_t before = d.offset();
    const FrameDecoder::Result r = d.next(m);
    out.last = r;
    if (r != FrameDecoder::Result::kMessage) {
      if (r == FrameDecoder::Result::kError) {
        FUZZ_CHECK(!d.error().empty());
        out.error = d.error();
        // A failed decoder stays failed.
        FUZZ_CHECK(d.next(m) == FrameDecoder::Result::kError);
      }
      out.offset = d.offset();
      return;
    }
    std::vector<std::uint8_t> again = tessera::proto::encode(m);
    FUZZ_CHECK(d.offset() == before + again.size());
    FUZZ_CHECK(std::equal(again.begin(), again.end(), stream + before));
    FUZZ_CHECK(std::string(tessera::proto::messageTypeName(
                   static_cast<tessera::proto::MessageType>(again[6] | again[7] << 8))) != "unknown");
    out.frames.push_back(std::move(again));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // One whole frame.
  Message m;
  std::string error;
  if (tessera::proto::decodeFrame(data, size, m, error)) {
    const std::vector<std::uint8_t> again = tessera::proto::encode(m);
    FUZZ_CHECK(again.size() == size && std::equal(again.begin(), again.end(), data));
  } else {
    FUZZ_CHECK(!error.empty());
  }

  // The stream at once.
  Outcome whole;
  {
    FrameDecoder d;
    d.feed(data, size);
    drain(d, whole, data);
  }
  // The stream in pieces of 1, 2, 3, 5, 8, 13, ... bytes.
  Outcome pieces;
  {
    FrameDecoder d;
    std::size_t pos = 0, a = 1, b = 2;
    while (pos < size) {
      const std::size_t n = std::min(a, size - pos);
      d.feed(data + pos, n);
      pos += n;
      drain(d, pieces, data);
      if (pieces.last == FrameDecoder::Result::kError) break;
      const std::size_t c = a + b;
      a = b, b = c > 4096 ? 1 : c;
    }
  }
  FUZZ_CHECK(whole.frames == pieces.frames);
  FUZZ_CHECK(whole.last == pieces.last);
  FUZZ_CHECK(whole.error == pieces.error);
  FUZZ_CHECK(whole.offset == pieces.offset);
  return 0;
}
