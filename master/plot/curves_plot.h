// Learning curves of a run: coverage, QD score and max fitness from metrics.csv, drawn with
// cairo against evaluations and against optimisation-loop time.
#pragma once

#include <string>
#include <vector>

namespace qdfleet {

// The columns of metrics.csv the curves use, one entry per row (generation).
struct MetricsTable {
  std::vector<double> evaluations, loop_s, coverage, qd_score, max_fitness;
  size_t rows() const { return evaluations.size(); }
};

// Reads a metrics.csv written by the master (columns found by their header names:
// generation, evaluations, loop_s, coverage, qd_score, max_fitness; others are ignored).
// Throws ConfigError when the file cannot be read, a column is missing, a row is malformed,
// or the generations are not consecutive (rows missing or out of order).
MetricsTable read_metrics_csv(const std::string& path);

// A 2 x 3 panel figure: rows coverage (%), QD score, max fitness; columns against
// evaluations and against loop time (s). Non-finite values (max fitness of an empty archive)
// are left out. Throws ConfigError as read_metrics_csv does or when there are no rows,
// std::runtime_error when the PNG cannot be written. Any thread.
void plot_curves(const MetricsTable& table, const std::string& title, const std::string& png_path);
void plot_curves(const std::string& metrics_csv, const std::string& png_path);

}  // namespace qdfleet
