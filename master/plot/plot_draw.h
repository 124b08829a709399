// Small drawing helpers shared by the cairo plots (archive heatmaps, metric curves):
// the viridis colour map, aligned text, number formatting and "nice" axis ticks.
// Header-only; every function is pure or draws on the given cairo context.
#pragma once

#include <cairo.h>

#include "master/plot/png_file.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

namespace qdfleet {
namespace plot {

struct Rgb {
  double r, g, b;
};

// Viridis, sampled at 9 points and interpolated linearly; t is clamped to [0, 1].
inline Rgb viridis(double t) {
  static const std::array<Rgb, 9> stops = {{{0.267, 0.005, 0.329},
                                            {0.283, 0.141, 0.458},
                                            {0.254, 0.265, 0.530},
                                            {0.207, 0.372, 0.553},
                                            {0.164, 0.471, 0.558},
                                            {0.128, 0.567, 0.551},
                                            {0.135, 0.659, 0.518},
                                            {0.478, 0.821, 0.318},
                                            {0.993, 0.906, 0.144}}};
  if (!(t >= 0)) t = 0;  // also catches NaN
  t = std::min(t, 1.0) * (stops.size() - 1);
  const size_t i = std::min(static_cast<size_t>(t), stops.size() - 2);
  const double f = t - static_cast<double>(i);
  return {stops[i].r + f * (stops[i + 1].r - stops[i].r), stops[i].g + f * (stops[i + 1].g - stops[i].g),
          stops[i].b + f * (stops[i + 1].b - stops[i].b)};
}

// Draws `s` with its vertical centre at y; align_x 0 = left edge at x, 0.5 = centred,
// 1 = right edge at x.
inline void text(cairo_t* cr, double x, double y, const std::string& s, double align_x, double size) {
  cairo_set_font_size(cr, size);
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  cairo_move_to(cr, x - align_x * e.width - e.x_bearing, y - e.height / 2 - e.y_bearing);
  cairo_show_text(cr, s.c_str());
}

// Text rotated by -90 degrees (reading upwards), centred on (x, y).
inline void vertical_text(cairo_t* cr, double x, double y, const std::string& s, double size) {
  cairo_save(cr);
  cairo_translate(cr, x, y);
  cairo_rotate(cr, -M_PI / 2);
  text(cr, 0, 0, s, 0.5, size);
  cairo_restore(cr);
}

inline std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// Tick label: integers up to 10^7 in full, others with 3 significant digits.
inline std::string tick_label(double v) {
  char buf[32];
  if (std::fabs(v) < 1e7 && std::fabs(v - std::round(v)) < 1e-9 * std::max(1.0, std::fabs(v)))
    std::snprintf(buf, sizeof buf, "%.0f", v);
  else
    std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// About `target` tick values at multiples of 1, 2 or 5 x 10^k inside [lo, hi].
inline std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return ticks;
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw) break;
  }
  for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step)
    ticks.push_back(std::fabs(v) < 1e-12 * step ? 0.0 : v);
  return ticks;
}

}  // namespace plot
}  // namespace qdfleet
