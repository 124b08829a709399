// Test helper: reads a PNG with cairo and prints its size, the number of distinct colours
// and the share of pixels that are not white, so a script can tell a real plot from a
// blank or truncated file.
//   qd-png-probe FILE   ->   "WIDTH HEIGHT COLOURS NONWHITE_PERCENT"
#include <cairo.h>

#include <cstdint>
#include <cstdio>
#include <unordered_set>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: qd-png-probe FILE\n");
    return 2;
  }
  cairo_surface_t* s = cairo_image_surface_create_from_png(argv[1]);
  if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS) {
    std::fprintf(stderr, "qd-png-probe: %s: %s\n", argv[1], cairo_status_to_string(cairo_surface_status(s)));
    cairo_surface_destroy(s);
    return 1;
  }
  const int w = cairo_image_surface_get_width(s), h = cairo_image_surface_get_height(s);
  const int stride = cairo_image_surface_get_stride(s);
  const unsigned char* data = cairo_image_surface_get_data(s);
  std::unordered_set<uint32_t> colours;
  long nonwhite = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const uint32_t p = reinterpret_cast<const uint32_t*>(data + y * stride)[x] & 0xFFFFFF;
      colours.insert(p);
      if (p != 0xFFFFFF) ++nonwhite;
    }
  std::printf("%d %d %zu %.1f\n", w, h, colours.size(), w * h > 0 ? 100.0 * nonwhite / (w * h) : 0.0);
  cairo_surface_destroy(s);
  return 0;
}
