// test_screen_dump FILE.ppm: writes what the X server's screen shows (the
// root window, every mapped window on it) as a binary PPM, so that a window
// test can compare what the tiles' windows show with their captures. Exits
// 2 when the screen is not TrueColor with 8 bits a channel, 1 when there is
// no display or the file cannot be written.
#include <X11/Xlib.h>
#include <X11/Xutil.h>

#include <cstdio>

namespace {

// The position of the lowest set bit of `mask`, and its width in bits.
void maskShape(unsigned long mask, int& shift, int& bits) {
  shift = 0;
  bits = 0;
  while (mask != 0 && (mask & 1ul) == 0) {
    mask >>= 1;
    ++shift;
  }
  while ((mask & 1ul) != 0) {
    mask >>= 1;
    ++bits;
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: test_screen_dump FILE.ppm\n");
    return 1;
  }
  Display* display = XOpenDisplay(nullptr);
  if (display == nullptr) {
    std::fprintf(stderr, "test_screen_dump: cannot open the X display (is DISPLAY set?)\n");
    return 1;
  }
  const Window root = DefaultRootWindow(display);
  XWindowAttributes attributes;
  XGetWindowAttributes(display, root, &attributes);
  XImage* image = XGetImage(display, root, 0, 0, static_cast<unsigned>(attributes.width),
                            static_cast<unsigned>(attributes.height), AllPlanes, ZPixmap);
  if (image == nullptr) {
    std::fprintf(stderr, "test_screen_dump: XGetImage of the root window failed\n");
    XCloseDisplay(display);
    return 1;
  }
  int shift[3], bits[3];
  maskShape(image->red_mask, shift[0], bits[0]);
  maskShape(image->green_mask, shift[1], bits[1]);
  maskShape(image->blue_mask, shift[2], bits[2]);
  if (bits[0] != 8 || bits[1] != 8 || bits[2] != 8) {
    std::fprintf(stderr, "test_screen_dump: the screen has %d/%d/%d bits of red/green/blue, not 8 each\n", bits[0],
                 bits[1], bits[2]);
    XDestroyImage(image);
    XCloseDisplay(display);
    return 2;
  }
  std::FILE* out = std::fopen(argv[1], "wb");
  if (out == nullptr) {
    std::fprintf(stderr, "test_screen_dump: cannot write %s\n", argv[1]);
    XDestroyImage(image);
    XCloseDisplay(display);
    return 1;
  }
  std::fprintf(out, "P6\n%d %d\n255\n", attributes.width, attributes.height);
  for (int y = 0; y < attributes.height; ++y) {
    for (int x = 0; x < attributes.width; ++x) {
      const unsigned long pixel = XGetPixel(image, x, y);
      const unsigned char rgb[3] = {static_cast<unsigned char>(pixel >> shift[0]),
                                    static_cast<unsigned char>(pixel >> shift[1]),
                                    static_cast<unsigned char>(pixel >> shift[2])};
      std::fwrite(rgb, 1, 3, out);
    }
  }
  const bool written = std::fclose(out) == 0;
  XDestroyImage(image);
  XCloseDisplay(display);
  return written ? 0 : 1;
}
