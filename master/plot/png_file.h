// A cairo image surface written as a PNG file: 8-bit RGB with fast compression (zlib level 1
// and no row filters), about a third of cairo's own writer's time for the same pixels.
#pragma once

#include <cairo.h>

#include <string>

namespace qdfleet::plot {

// Writes the surface (CAIRO_FORMAT_RGB24 or ARGB32, drawn opaque) to `path` and destroys
// it, whether or not the write succeeds; throws std::runtime_error naming the file on
// failure.
void write_png_and_destroy(cairo_surface_t* surface, const std::string& path);

}  // namespace qdfleet::plot
