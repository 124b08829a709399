#include "archive_plot.h"

#include <cairo.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "config_error.h"
#include "metrics.h"

namespace qdfleet {

namespace {

constexpr int kPlot = 560;     // plot area, pixels per side
constexpr int kLeft = 80, kTop = 56, kRight = 130, kBottom = 70;

struct Rgb {
  double r, g, b;
};

// Viridis, sampled at 9 points and interpolated linearly.
Rgb viridis(double t) {
  static const std::array<Rgb, 9> stops = {{{0.267, 0.005, 0.329},
                                            {0.283, 0.141, 0.458},
                                            {0.254, 0.265, 0.530},
                                            {0.207, 0.372, 0.553},
                                            {0.164, 0.471, 0.558},
                                            {0.128, 0.567, 0.551},
                                            {0.135, 0.659, 0.518},
                                            {0.478, 0.821, 0.318},
                                            {0.993, 0.906, 0.144}}};
  t = std::clamp(t, 0.0, 1.0) * (stops.size() - 1);
  const size_t i = std::min(static_cast<size_t>(t), stops.size() - 2);
  const double f = t - static_cast<double>(i);
  return {stops[i].r + f * (stops[i + 1].r - stops[i].r), stops[i].g + f * (stops[i + 1].g - stops[i].g),
          stops[i].b + f * (stops[i + 1].b - stops[i].b)};
}

void text(cairo_t* cr, double x, double y, const std::string& s, double align_x, double size) {
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  cairo_move_to(cr, x - align_x * e.width - e.x_bearing, y - e.height / 2 - e.y_bearing);
  cairo_show_text(cr, s.c_str());
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

}  // namespace

void plot_archive(const Archive& archive, const TaskSpec& spec, const std::string& title,
                  const std::string& png_path) {
  if (archive.descriptor_dim() != 2)
    throw ConfigError("plot: only 2-D descriptors can be drawn (this archive has " +
                      std::to_string(archive.descriptor_dim()) + ")");
  const Eigen::VectorXd& lo = spec.descriptor_lower;
  const Eigen::VectorXd& hi = spec.descriptor_upper;
  const Eigen::VectorXd& fit = archive.fitness();
  double fmin = INFINITY, fmax = -INFINITY;
  for (int c : archive.filled_cells()) {
    fmin = std::min(fmin, fit[c]);
    fmax = std::max(fmax, fit[c]);
  }
  const double span = fmax > fmin ? fmax - fmin : 1.0;

  // Cell of every pixel (pixel centres, y axis pointing up).
  std::vector<int> cell(static_cast<size_t>(kPlot) * kPlot);
  for (int py = 0; py < kPlot; ++py)
    for (int px = 0; px < kPlot; ++px) {
      const double d[2] = {lo[0] + (hi[0] - lo[0]) * (px + 0.5) / kPlot,
                           hi[1] - (hi[1] - lo[1]) * (py + 0.5) / kPlot};
      cell[static_cast<size_t>(py) * kPlot + px] = archive.locator().locate(d);
    }
  const bool outline = archive.cells() <= 4096;

  const int width = kLeft + kPlot + kRight, height = kTop + kPlot + kBottom;
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height);
  unsigned char* px = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  cairo_surface_flush(surface);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      auto* p = reinterpret_cast<uint32_t*>(px + y * stride) + x;
      *p = 0xFFFFFF;
    }
  for (int y = 0; y < kPlot; ++y)
    for (int x = 0; x < kPlot; ++x) {
      const int c = cell[static_cast<size_t>(y) * kPlot + x];
      Rgb col{0.90, 0.90, 0.90};
      if (archive.is_filled(c)) col = viridis((fit[c] - fmin) / span);
      const bool edge = outline && ((x + 1 < kPlot && cell[static_cast<size_t>(y) * kPlot + x + 1] != c) ||
                                    (y + 1 < kPlot && cell[static_cast<size_t>(y + 1) * kPlot + x] != c));
      if (edge) col = {col.r * 0.55, col.g * 0.55, col.b * 0.55};
      auto* p = reinterpret_cast<uint32_t*>(px + (kTop + y) * stride) + (kLeft + x);
      *p = (static_cast<uint32_t>(col.r * 255) << 16) | (static_cast<uint32_t>(col.g * 255) << 8) |
           static_cast<uint32_t>(col.b * 255);
    }
  cairo_surface_mark_dirty(surface);

  cairo_t* cr = cairo_create(surface);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, kLeft - 0.5, kTop - 0.5, kPlot + 1, kPlot + 1);
  cairo_stroke(cr);
  for (int i = 0; i <= 4; ++i) {
    const double f = i / 4.0;
    const double x = kLeft + f * kPlot, y = kTop + kPlot - f * kPlot;
    cairo_move_to(cr, x, kTop + kPlot);
    cairo_line_to(cr, x, kTop + kPlot + 5);
    cairo_move_to(cr, kLeft, y);
    cairo_line_to(cr, kLeft - 5, y);
    cairo_stroke(cr);
    text(cr, x, kTop + kPlot + 16, num(lo[0] + f * (hi[0] - lo[0])), 0.5, 12);
    text(cr, kLeft - 8, y, num(lo[1] + f * (hi[1] - lo[1])), 1.0, 12);
  }
  text(cr, kLeft + kPlot / 2.0, kTop + kPlot + 44, "descriptor 1", 0.5, 14);
  cairo_save(cr);
  cairo_translate(cr, 24, kTop + kPlot / 2.0);
  cairo_rotate(cr, -M_PI / 2);
  text(cr, 0, 0, "descriptor 2", 0.5, 14);
  cairo_restore(cr);
  const Metrics m = compute_metrics(archive, spec.qd_offset);
  char sub[160];
  std::snprintf(sub, sizeof sub, "%d cells, coverage %.1f%%, QD score %.4g, max fitness %.4g",
                archive.cells(), m.coverage, m.qd_score, m.max_fitness);
  text(cr, kLeft + kPlot / 2.0, 18, title, 0.5, 16);
  text(cr, kLeft + kPlot / 2.0, 38, sub, 0.5, 12);

  // Colour bar.
  const double bx = kLeft + kPlot + 30, bw = 20;
  for (int i = 0; i < kPlot; ++i) {
    const Rgb c = viridis(1.0 - static_cast<double>(i) / (kPlot - 1));
    cairo_set_source_rgb(cr, c.r, c.g, c.b);
    cairo_rectangle(cr, bx, kTop + i, bw, 1);
    cairo_fill(cr);
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_rectangle(cr, bx - 0.5, kTop - 0.5, bw + 1, kPlot + 1);
  cairo_stroke(cr);
  if (m.filled > 0) {
    for (int i = 0; i <= 4; ++i) {
      const double f = i / 4.0;
      text(cr, bx + bw + 6, kTop + kPlot - f * kPlot, num(fmin + f * span), 0.0, 11);
    }
  }
  cairo_save(cr);
  cairo_translate(cr, width - 14, kTop + kPlot / 2.0);
  cairo_rotate(cr, -M_PI / 2);
  text(cr, 0, 0, "fitness", 0.5, 14);
  cairo_restore(cr);
  cairo_destroy(cr);
  const cairo_status_t st = cairo_surface_write_to_png(surface, png_path.c_str());
  cairo_surface_destroy(surface);
  if (st != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error("cannot write " + png_path + ": " + cairo_status_to_string(st));
}

}  // namespace qdfleet
