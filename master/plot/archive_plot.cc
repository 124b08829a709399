#include "master/plot/archive_plot.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <vector>

#include "common/config_error.h"
#include "master/archive/metrics.h"
#include "master/plot/plot_draw.h"

namespace qdfleet {

namespace {

using plot::Rgb;

constexpr int kPlot = 560;  // plot area, pixels per side
constexpr int kLeft = 80, kTop = 56, kRight = 130, kBottom = 70;
constexpr Rgb kEmpty{0.90, 0.90, 0.90};

struct FitnessRange {
  double min = 0, span = 1;
  double at(double f) const { return (f - min) / span; }
};

FitnessRange fitness_range(const Archive& archive) {
  const Eigen::VectorXd& fit = archive.fitness();
  double fmin = INFINITY, fmax = -INFINITY;
  for (int c : archive.filled_cells()) {
    fmin = std::min(fmin, fit[c]);
    fmax = std::max(fmax, fit[c]);
  }
  FitnessRange r;
  if (std::isfinite(fmin)) r.min = fmin;
  r.span = fmax > fmin ? fmax - fmin : 1.0;
  return r;
}

uint32_t pack(Rgb c) {
  return (static_cast<uint32_t>(c.r * 255) << 16) | (static_cast<uint32_t>(c.g * 255) << 8) |
         static_cast<uint32_t>(c.b * 255);
}

cairo_surface_t* white_surface(int width, int height) {
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height);
  if (cairo_surface_status(surface) != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error("cannot create a cairo surface");
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_destroy(cr);
  return surface;
}

// Title, metrics subtitle, colour bar on the right of the plot area.
void draw_frame(cairo_t* cr, const Archive& archive, const TaskSpec& spec, const std::string& title,
                const FitnessRange& range, int width) {
  const Metrics m = compute_metrics(archive, spec.qd_offset);
  char sub[200];
  std::snprintf(sub, sizeof sub, "%d cells, %dD, coverage %.1f%%, QD score %.4g, max fitness %.4g",
                archive.cells(), archive.descriptor_dim(), m.coverage, m.qd_score, m.max_fitness);
  cairo_set_source_rgb(cr, 0, 0, 0);
  plot::text(cr, kLeft + kPlot / 2.0, 18, title, 0.5, 16);
  plot::text(cr, kLeft + kPlot / 2.0, 38, sub, 0.5, 12);

  const double bx = kLeft + kPlot + 30, bw = 20;
  for (int i = 0; i < kPlot; ++i) {
    const Rgb c = plot::viridis(1.0 - static_cast<double>(i) / (kPlot - 1));
    cairo_set_source_rgb(cr, c.r, c.g, c.b);
    cairo_rectangle(cr, bx, kTop + i, bw, 1);
    cairo_fill(cr);
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, bx - 0.5, kTop - 0.5, bw + 1, kPlot + 1);
  cairo_stroke(cr);
  if (m.filled > 0) {
    for (int i = 0; i <= 4; ++i) {
      const double f = i / 4.0;
      plot::text(cr, bx + bw + 6, kTop + kPlot - f * kPlot, plot::num(range.min + f * range.span), 0.0, 11);
    }
  } else {
    plot::text(cr, bx + bw + 6, kTop + kPlot / 2.0, "empty", 0.0, 11);
  }
  plot::vertical_text(cr, width - 14, kTop + kPlot / 2.0, "fitness", 14);
}

std::string label(int dim) { return "descriptor " + std::to_string(dim + 1); }

// 2-D: colour every pixel by the cell its descriptor falls in.
void plot_2d(const Archive& archive, const TaskSpec& spec, const std::string& title,
             const std::string& png_path) {
  const Eigen::VectorXd& lo = spec.descriptor_lower;
  const Eigen::VectorXd& hi = spec.descriptor_upper;
  const Eigen::VectorXd& fit = archive.fitness();
  const FitnessRange range = fitness_range(archive);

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
  cairo_surface_t* surface = white_surface(width, height);
  cairo_surface_flush(surface);
  unsigned char* px = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  for (int y = 0; y < kPlot; ++y)
    for (int x = 0; x < kPlot; ++x) {
      const int c = cell[static_cast<size_t>(y) * kPlot + x];
      Rgb col = archive.is_filled(c) ? plot::viridis(range.at(fit[c])) : kEmpty;
      const bool edge = outline && ((x + 1 < kPlot && cell[static_cast<size_t>(y) * kPlot + x + 1] != c) ||
                                    (y + 1 < kPlot && cell[static_cast<size_t>(y + 1) * kPlot + x] != c));
      if (edge) col = {col.r * 0.55, col.g * 0.55, col.b * 0.55};
      reinterpret_cast<uint32_t*>(px + (kTop + y) * stride)[kLeft + x] = pack(col);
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
    plot::text(cr, x, kTop + kPlot + 16, plot::num(lo[0] + f * (hi[0] - lo[0])), 0.5, 12);
    plot::text(cr, kLeft - 8, y, plot::num(lo[1] + f * (hi[1] - lo[1])), 1.0, 12);
  }
  plot::text(cr, kLeft + kPlot / 2.0, kTop + kPlot + 44, label(0), 0.5, 14);
  plot::vertical_text(cr, 24, kTop + kPlot / 2.0, label(1), 14);
  draw_frame(cr, archive, spec, title, range, width);
  cairo_destroy(cr);
  plot::write_png_and_destroy(surface, png_path);
}

// Nested grids: descriptors paired (0,1) innermost, (2,3) next, ...; bins of the outer
// pairs are blocks separated by gaps.
class NestedLayout {
 public:
  NestedLayout(std::vector<int> bins) : bins_(std::move(bins)), levels_(static_cast<int>(bins_.size()) / 2) {}

  struct Rect {
    double x, y, w, h;
  };

  // Rectangle of the bin with multi-index idx (idx[k] in [0, bins[k])), y pointing up.
  Rect rect(const std::vector<int>& idx) const {
    Rect r{static_cast<double>(kLeft), static_cast<double>(kTop), static_cast<double>(kPlot),
           static_cast<double>(kPlot)};
    for (int l = levels_ - 1; l >= 0; --l) step(r, l, idx[2 * l], idx[2 * l + 1]);
    return r;
  }
  // Rectangle of an outermost block.
  Rect outer_block(int ix, int iy) const {
    Rect r{static_cast<double>(kLeft), static_cast<double>(kTop), static_cast<double>(kPlot),
           static_cast<double>(kPlot)};
    step(r, levels_ - 1, ix, iy);
    return r;
  }
  int levels() const { return levels_; }

 private:
  void step(Rect& r, int level, int ix, int iy) const {
    const int nx = bins_[2 * level], ny = bins_[2 * level + 1];
    const double want = level == 0 ? 0.0 : (level == 1 ? 3.0 : 8.0);
    const double gx = nx > 1 ? std::min(want, 0.2 * r.w / nx) : 0.0;
    const double gy = ny > 1 ? std::min(want, 0.2 * r.h / ny) : 0.0;
    const double cw = (r.w - (nx - 1) * gx) / nx, ch = (r.h - (ny - 1) * gy) / ny;
    r.x += ix * (cw + gx);
    r.y += (ny - 1 - iy) * (ch + gy);
    r.w = cw;
    r.h = ch;
  }
  std::vector<int> bins_;
  int levels_;
};

void plot_nested(const Archive& archive, const TaskSpec& spec, const std::string& title,
                 const std::string& png_path) {
  const int d = archive.descriptor_dim();
  const int dims = d + d % 2;
  const int levels = dims / 2;
  std::vector<int> bins(dims, 1);
  std::vector<double> lo(dims, 0.0), hi(dims, 1.0);
  for (int k = 0; k < d; ++k) {
    lo[k] = spec.descriptor_lower[k];
    hi[k] = spec.descriptor_upper[k];
  }
  const auto* grid = dynamic_cast<const GridLocator*>(&archive.locator());
  if (grid) {
    for (int k = 0; k < d; ++k) bins[k] = static_cast<int>(grid->shape()[k]);
  } else {
    const int per_dim = static_cast<int>(std::lround(std::pow(archive.cells(), 1.0 / d)));
    for (int k = 0; k < d; ++k) bins[k] = std::clamp(per_dim, 2, 64);
  }
  double total_d = 1;
  for (int b : bins) total_d *= b;
  if (total_d > 4e6)
    throw ConfigError("plot: " + std::to_string(static_cast<long long>(total_d)) +
                      " bins are too many to draw in nested grids");
  const size_t total = static_cast<size_t>(total_d);
  std::vector<size_t> stride(dims, 1);
  for (int k = 1; k < dims; ++k) stride[k] = stride[k - 1] * static_cast<size_t>(bins[k - 1]);

  // Best fitness per bin.
  const Eigen::VectorXd& fit = archive.fitness();
  const Eigen::MatrixXd& desc = archive.descriptors();
  std::vector<double> best(total, -std::numeric_limits<double>::infinity());
  std::vector<uint8_t> filled(total, 0);
  for (int c : archive.filled_cells()) {
    size_t flat = 0;
    for (int k = 0; k < d; ++k) {
      int i;
      if (grid) {
        i = static_cast<int>((static_cast<size_t>(c) / stride[k]) % static_cast<size_t>(bins[k]));
      } else {
        const double t = (desc(k, c) - lo[k]) / (hi[k] - lo[k]);
        i = std::clamp(static_cast<int>(std::floor(t * bins[k])), 0, bins[k] - 1);
      }
      flat += static_cast<size_t>(i) * stride[k];
    }
    filled[flat] = 1;
    best[flat] = std::max(best[flat], fit[c]);
  }

  const FitnessRange range = fitness_range(archive);
  const NestedLayout layout(bins);
  const int bottom = kBottom + 16 * levels;
  const int width = kLeft + kPlot + kRight, height = kTop + kPlot + bottom;
  cairo_surface_t* surface = white_surface(width, height);
  cairo_t* cr = cairo_create(surface);
  cairo_set_antialias(cr, CAIRO_ANTIALIAS_NONE);
  std::vector<int> idx(dims, 0);
  for (size_t flat = 0; flat < total; ++flat) {
    for (int k = 0; k < dims; ++k) idx[k] = static_cast<int>((flat / stride[k]) % static_cast<size_t>(bins[k]));
    const NestedLayout::Rect r = layout.rect(idx);
    const Rgb col = filled[flat] ? plot::viridis(range.at(best[flat])) : kEmpty;
    cairo_set_source_rgb(cr, col.r, col.g, col.b);
    cairo_rectangle(cr, r.x, r.y, r.w, r.h);
    cairo_fill(cr);
    if (r.w >= 6 && r.h >= 6) {  // outline squares large enough to tell apart
      cairo_set_source_rgb(cr, col.r * 0.7, col.g * 0.7, col.b * 0.7);
      cairo_set_line_width(cr, 1.0);
      cairo_rectangle(cr, r.x + 0.5, r.y + 0.5, r.w - 1, r.h - 1);
      cairo_stroke(cr);
    }
  }
  cairo_set_antialias(cr, CAIRO_ANTIALIAS_DEFAULT);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);

  // Outermost blocks: outline, ticks at block edges labelled with descriptor values.
  const int ox = 2 * (levels - 1), oy = ox + 1;
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1.0);
  if (levels > 1) {
    for (int by = 0; by < bins[oy]; ++by)
      for (int bx = 0; bx < bins[ox]; ++bx) {
        const NestedLayout::Rect r = layout.outer_block(bx, by);
        cairo_rectangle(cr, r.x - 0.5, r.y - 0.5, r.w + 1, r.h + 1);
      }
    cairo_stroke(cr);
  } else {
    cairo_rectangle(cr, kLeft - 0.5, kTop - 0.5, kPlot + 1, kPlot + 1);
    cairo_stroke(cr);
  }
  auto edge_ticks = [&](int dim, bool x_axis) {
    const int n = bins[dim];
    if (dim >= d) return;  // the dummy partner of an odd dimension
    const int every = std::max(1, (n + 9) / 10);
    for (int i = 0; i <= n; i += every) {
      // Edge i: left/bottom side of block i, or the far side of the last block.
      const bool last = i == n;
      const NestedLayout::Rect r = x_axis ? layout.outer_block(last ? n - 1 : i, 0)
                                          : layout.outer_block(0, last ? n - 1 : i);
      const double v = lo[dim] + (hi[dim] - lo[dim]) * i / n;
      if (x_axis) {
        const double x = last ? r.x + r.w : r.x;
        cairo_move_to(cr, x, kTop + kPlot);
        cairo_line_to(cr, x, kTop + kPlot + 5);
        cairo_stroke(cr);
        plot::text(cr, x, kTop + kPlot + 16, plot::num(v), 0.5, 12);
      } else {
        const double y = last ? r.y : r.y + r.h;
        cairo_move_to(cr, kLeft, y);
        cairo_line_to(cr, kLeft - 5, y);
        cairo_stroke(cr);
        plot::text(cr, kLeft - 8, y, plot::num(v), 1.0, 12);
      }
    }
  };
  edge_ticks(ox, true);
  edge_ticks(oy, false);
  const std::string outer = levels > 1 ? " (blocks)" : "";
  plot::text(cr, kLeft + kPlot / 2.0, kTop + kPlot + 40, ox < d ? label(ox) + outer : "", 0.5, 14);
  plot::vertical_text(cr, 24, kTop + kPlot / 2.0, oy < d ? label(oy) + outer : "(one bin)", 14);
  // One legend line per inner level, from the outside in.
  for (int l = levels - 2; l >= 0; --l) {
    char line[200];
    const int ix = 2 * l, iy = ix + 1;
    const std::string where = l == 0 ? "inside each block" : "inside each block, middle level";
    if (iy < d)
      std::snprintf(line, sizeof line, "%s: descriptor %d along x in [%s, %s], descriptor %d along y in [%s, %s]",
                    where.c_str(), ix + 1, plot::num(lo[ix]).c_str(), plot::num(hi[ix]).c_str(), iy + 1,
                    plot::num(lo[iy]).c_str(), plot::num(hi[iy]).c_str());
    else
      std::snprintf(line, sizeof line, "%s: descriptor %d along x in [%s, %s]", where.c_str(), ix + 1,
                    plot::num(lo[ix]).c_str(), plot::num(hi[ix]).c_str());
    plot::text(cr, kLeft + kPlot / 2.0, kTop + kPlot + 62 + 16 * (levels - 2 - l), line, 0.5, 11);
  }
  draw_frame(cr, archive, spec, title, range, width);
  cairo_destroy(cr);
  plot::write_png_and_destroy(surface, png_path);
}

}  // namespace

void plot_archive(const Archive& archive, const TaskSpec& spec, const std::string& title,
                  const std::string& png_path) {
  const int d = archive.descriptor_dim();
  if (d < 1 || d > kMaxPlotDescriptorDim)
    throw ConfigError("plot: descriptors of 1 to " + std::to_string(kMaxPlotDescriptorDim) +
                      " dimensions can be drawn (this archive has " + std::to_string(d) + ")");
  if (spec.descriptor_lower.size() != d || spec.descriptor_upper.size() != d)
    throw ConfigError("plot: the task's descriptor bounds do not match the archive");
  if (d == 2)
    plot_2d(archive, spec, title, png_path);
  else
    plot_nested(archive, spec, title, png_path);
}

}  // namespace qdfleet
