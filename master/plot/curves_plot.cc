#include "master/plot/curves_plot.h"

#include <cairo.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "common/config_error.h"
#include "master/plot/plot_draw.h"

namespace qdfleet {

namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) {
    while (!field.empty() && (field.back() == '\r' || field.back() == ' ')) field.pop_back();
    out.push_back(field);
  }
  return out;
}

constexpr int kPanelW = 430, kPanelH = 220;
constexpr int kMarginL = 86, kMarginR = 24, kMarginT = 40, kMarginB = 52;
constexpr int kTitleH = 46;

struct Series {
  const std::vector<double>* x;
  const std::vector<double>* y;
};

// One panel at (x0, y0): frame, ticks, labels and the polyline of finite points.
void draw_panel(cairo_t* cr, double x0, double y0, const Series& s, const std::string& xlabel,
                const std::string& ylabel) {
  const double px = x0 + kMarginL, py = y0 + kMarginT;
  const double pw = kPanelW - kMarginL - kMarginR, ph = kPanelH - kMarginT - kMarginB;
  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
  for (size_t i = 0; i < s.x->size(); ++i) {
    const double x = (*s.x)[i], y = (*s.y)[i];
    if (!std::isfinite(x) || !std::isfinite(y)) continue;
    xmin = std::min(xmin, x);
    xmax = std::max(xmax, x);
    ymin = std::min(ymin, y);
    ymax = std::max(ymax, y);
  }
  const bool any = std::isfinite(xmin);
  if (!any) {
    xmin = ymin = 0;
    xmax = ymax = 1;
  }
  if (!(xmax > xmin)) {
    xmin -= 0.5 * std::max(1.0, std::fabs(xmin));
    xmax = xmin + std::max(1.0, 2 * std::fabs(xmax));
  }
  if (!(ymax > ymin)) {
    const double pad = 0.05 * std::max(1e-9, std::fabs(ymin));
    ymin -= pad;
    ymax += pad;
  } else {
    const double pad = 0.05 * (ymax - ymin);
    ymin -= pad;
    ymax += pad;
  }
  auto X = [&](double v) { return px + (v - xmin) / (xmax - xmin) * pw; };
  auto Y = [&](double v) { return py + ph - (v - ymin) / (ymax - ymin) * ph; };

  cairo_set_line_width(cr, 1.0);
  for (double t : plot::nice_ticks(ymin, ymax, 5)) {  // grid lines and labels
    cairo_set_source_rgb(cr, 0.88, 0.88, 0.88);
    cairo_move_to(cr, px, std::round(Y(t)) + 0.5);
    cairo_line_to(cr, px + pw, std::round(Y(t)) + 0.5);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    plot::text(cr, px - 6, Y(t), plot::tick_label(t), 1.0, 11);
  }
  for (double t : plot::nice_ticks(xmin, xmax, 5)) {
    cairo_set_source_rgb(cr, 0.88, 0.88, 0.88);
    cairo_move_to(cr, std::round(X(t)) + 0.5, py);
    cairo_line_to(cr, std::round(X(t)) + 0.5, py + ph);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_move_to(cr, std::round(X(t)) + 0.5, py + ph);
    cairo_line_to(cr, std::round(X(t)) + 0.5, py + ph + 4);
    cairo_stroke(cr);
    plot::text(cr, X(t), py + ph + 14, plot::tick_label(t), 0.5, 11);
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_rectangle(cr, px - 0.5, py - 0.5, pw + 1, ph + 1);
  cairo_stroke(cr);
  plot::text(cr, px + pw / 2, py + ph + 34, xlabel, 0.5, 12);
  plot::text(cr, px + pw / 2, y0 + kMarginT / 2.0 + 2, ylabel, 0.5, 13);

  if (!any) {
    plot::text(cr, px + pw / 2, py + ph / 2, "no data", 0.5, 12);
    return;
  }
  const plot::Rgb c = plot::viridis(0.25);
  cairo_set_source_rgb(cr, c.r, c.g, c.b);
  cairo_set_line_width(cr, 2.0);
  cairo_rectangle(cr, px, py, pw, ph);
  cairo_save(cr);
  cairo_clip(cr);
  bool started = false;
  size_t points = 0;
  for (size_t i = 0; i < s.x->size(); ++i) {
    const double x = (*s.x)[i], y = (*s.y)[i];
    if (!std::isfinite(x) || !std::isfinite(y)) continue;
    ++points;
    if (!started) cairo_move_to(cr, X(x), Y(y));
    else cairo_line_to(cr, X(x), Y(y));
    started = true;
  }
  cairo_stroke(cr);
  if (points == 1) {  // a single generation: a dot, not an invisible line
    for (size_t i = 0; i < s.x->size(); ++i)
      if (std::isfinite((*s.x)[i]) && std::isfinite((*s.y)[i])) cairo_arc(cr, X((*s.x)[i]), Y((*s.y)[i]), 3, 0, 2 * M_PI);
    cairo_fill(cr);
  }
  cairo_restore(cr);
}

}  // namespace

MetricsTable read_metrics_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open metrics file");
  std::string line;
  if (!std::getline(in, line)) throw ConfigError(path + ": empty metrics file (no header)");
  const std::vector<std::string> header = split_csv(line);
  const char* wanted[] = {"evaluations", "loop_s", "coverage", "qd_score", "max_fitness", "generation"};
  size_t column[6];
  for (int k = 0; k < 6; ++k) {
    const auto it = std::find(header.begin(), header.end(), wanted[k]);
    if (it == header.end()) throw ConfigError(path + ": no column '" + wanted[k] + "' in the header");
    column[k] = static_cast<size_t>(it - header.begin());
  }
  MetricsTable t;
  std::vector<double> generations;
  std::vector<double>* out[] = {&t.evaluations, &t.loop_s, &t.coverage, &t.qd_score, &t.max_fitness,
                                &generations};
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string> f = split_csv(line);
    if (f.size() < header.size())
      throw ConfigError(path + ":" + std::to_string(line_no) + ": expected " + std::to_string(header.size()) +
                        " fields, found " + std::to_string(f.size()));
    for (int k = 0; k < 6; ++k) {
      const std::string& s = f[column[k]];
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(s.c_str(), &end);
      if (s.empty() || end != s.c_str() + s.size())
        throw ConfigError(path + ":" + std::to_string(line_no) + ": '" + s + "' is not a number (column " +
                          wanted[k] + ")");
      out[k]->push_back(v);
    }
    // One row per generation, in order: a gap or a step back means lost or mixed-up rows
    // (a write that failed, two runs in one file), which a curve would hide.
    const size_t n = generations.size();
    if (n > 1 && generations[n - 1] != generations[n - 2] + 1)
      throw ConfigError(path + ":" + std::to_string(line_no) + ": generation " +
                        f[column[5]] + " follows generation " +
                        std::to_string(static_cast<long long>(generations[n - 2])) +
                        " (rows missing or out of order)");
    if (n > 1 && t.evaluations[n - 1] < t.evaluations[n - 2])
      throw ConfigError(path + ":" + std::to_string(line_no) + ": evaluations go down");
  }
  return t;
}

void plot_curves(const MetricsTable& t, const std::string& title, const std::string& png_path) {
  if (t.rows() == 0) throw ConfigError("curves: the metrics table has no rows");
  const int width = 2 * kPanelW, height = kTitleH + 3 * kPanelH;
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height);
  cairo_t* cr = cairo_create(surface);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_source_rgb(cr, 0, 0, 0);
  plot::text(cr, width / 2.0, 16, title, 0.5, 16);
  char sub[160];
  std::snprintf(sub, sizeof sub, "%zu generations, %.0f evaluations, %.3g s loop time, final coverage %.2f%%",
                t.rows(), t.evaluations.back(), t.loop_s.back(), t.coverage.back());
  plot::text(cr, width / 2.0, 34, sub, 0.5, 12);
  const std::vector<double>* ys[] = {&t.coverage, &t.qd_score, &t.max_fitness};
  const char* ylabels[] = {"coverage (%)", "QD score", "max fitness"};
  const std::vector<double>* xs[] = {&t.evaluations, &t.loop_s};
  const char* xlabels[] = {"evaluations", "time (s, optimisation loop)"};
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 2; ++col)
      draw_panel(cr, col * kPanelW, kTitleH + row * kPanelH, Series{xs[col], ys[row]}, xlabels[col],
                 ylabels[row]);
  cairo_destroy(cr);
  plot::write_png_and_destroy(surface, png_path);
}

void plot_curves(const std::string& metrics_csv, const std::string& png_path) {
  plot_curves(read_metrics_csv(metrics_csv), metrics_csv, png_path);
}

}  // namespace qdfleet
