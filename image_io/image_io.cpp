// Image files, comparison and labels through OpenImageIO (ImageOutput,
// ImageInput, ImageBufAlgo::compare and render_text). Writes go to a
// temporary name that is renamed into place.
#include "image_io/image_io.h"

#include <cstdio>
#include <filesystem>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

namespace tessera {
namespace {

OIIO::ImageBuf wrap(const RgbImage& image) {
  OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::UINT8);
  OIIO::ImageBuf buf(spec);
  buf.set_pixels(OIIO::ROI::All(), OIIO::TypeDesc::UINT8, image.pixels.data());
  return buf;
}

}  // namespace

bool writeImage(const std::string& path, const RgbImage& image, std::string& error) {
  // The temporary keeps the real extension so OpenImageIO picks the format.
  const std::filesystem::path target(path);
  const std::filesystem::path tmp =
      target.parent_path() / (".tmp-" + target.stem().string() + target.extension().string());
  auto out = OIIO::ImageOutput::create(path);
  if (!out) {
    error = path + ": no image writer for this extension: " + OIIO::geterror();
    return false;
  }
  OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::UINT8);
  if (!out->open(tmp.string(), spec) || !out->write_image(OIIO::TypeDesc::UINT8, image.pixels.data()) ||
      !out->close()) {
    error = path + ": " + out->geterror();
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    return false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, target, ec);
  if (ec) {
    error = path + ": cannot rename from " + tmp.string() + ": " + ec.message();
    return false;
  }
  return true;
}

bool readImage(const std::string& path, RgbImage& image, std::string& error) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) {
    error = path + ": " + OIIO::geterror();
    return false;
  }
  const OIIO::ImageSpec& spec = in->spec();
  std::vector<std::uint8_t> all(static_cast<std::size_t>(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, all.data())) {
    error = path + ": " + in->geterror();
    return false;
  }
  image = RgbImage(spec.width, spec.height);
  const int nc = spec.nchannels;
  for (std::size_t i = 0, n = static_cast<std::size_t>(spec.width) * spec.height; i < n; ++i) {
    for (int c = 0; c < 3; ++c) image.pixels[i * 3 + c] = all[i * nc + (c < nc ? c : 0)];
  }
  return true;
}

bool compareImages(const RgbImage& a, const RgbImage& b, double threshold, ImageDifference& out, std::string& error) {
  if (a.width != b.width || a.height != b.height) {
    error = "images differ in size: " + std::to_string(a.width) + "x" + std::to_string(a.height) + " vs " +
            std::to_string(b.width) + "x" + std::to_string(b.height);
    return false;
  }
  const OIIO::ImageBuf ba = wrap(a), bb = wrap(b);
  const auto r = OIIO::ImageBufAlgo::compare(ba, bb, static_cast<float>(threshold), 1.0f);
  // OpenImageIO raises `error` also when pixels merely exceed the threshold;
  // only a message in geterror() means the comparison itself failed.
  if (r.error) {
    const std::string why = OIIO::geterror();
    if (!why.empty()) {
      error = "comparison failed: " + why;
      return false;
    }
  }
  out.psnr_db = r.PSNR;
  out.rms = r.rms_error;
  out.max_error = r.maxerror;
  out.pixels_over = static_cast<long long>(r.nfail + r.nwarn);
  out.pixels_total = static_cast<long long>(a.width) * a.height;
  return true;
}

bool drawText(RgbImage& image, int x, int y, const std::string& text, int height_px, const float rgb[3]) {
  OIIO::ImageBuf buf = wrap(image);
  const float color[3] = {rgb[0], rgb[1], rgb[2]};
  // DejaVu comes with fonts-dejavu-core (scripts/setup.sh); OpenImageIO
  // searches /usr/share/fonts for it.
  if (!OIIO::ImageBufAlgo::render_text(buf, x, y, text, height_px, "DejaVuSans", color,
                                       OIIO::ImageBufAlgo::TextAlignX::Left, OIIO::ImageBufAlgo::TextAlignY::Top, 1)) {
    OIIO::geterror();  // clear the message; a missing font is not fatal
    return false;
  }
  buf.get_pixels(OIIO::ROI::All(), OIIO::TypeDesc::UINT8, image.pixels.data());
  return true;
}

}  // namespace tessera
