// qd-archive: inspect a checkpoint's archive and a run's metrics.
//   qd-archive info CHECKPOINT                      task, cells, filled, metrics, digests
//   qd-archive export CHECKPOINT --format csv|npy [--genotypes] [--out FILE]
//   qd-archive plot CHECKPOINT --out archive.png    heatmap / Voronoi / nested grids
//   qd-archive curves metrics.csv --out curves.png  coverage, QD score, max fitness
// The digest (SHA-256, first 64 bits) covers the whole archive bit for bit: its cells
// (count, dimensions, centroids) and its elites (cells in selection order, fitness,
// descriptors, genotypes), so two runs produced the same archive exactly when their
// digests are equal. The state digest adds what the search goes on from: the emitter's
// state (ES means and moments, novelty archives, ...) and the generation and evaluation
// counters, so two runs are in the same state exactly when their state digests are equal.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>

#include "common/cli.h"
#include "common/config_error.h"
#include "common/sha256.h"
#include "common/tasks/task_plugin.h"
#include "master/archive/metrics.h"
#include "master/plot/archive_plot.h"
#include "master/plot/curves_plot.h"
#include "master/run/checkpoint.h"
#include "master/run/experiment.h"

using namespace qdfleet;

namespace {

int info(const std::string& path) {
  const checkpoint::Checkpoint cp = read_checkpoint(path);
  const Experiment e = Experiment::resume(cp, config::ExperimentConfig());
  const Metrics m = compute_metrics(*e.archive, e.spec.qd_offset);
  const std::string digest = archive_digest(cp);
  checkpoint::Checkpoint state;
  *state.mutable_archive() = cp.archive();
  state.set_emitter_state(cp.emitter_state());
  state.set_generation(cp.generation());
  state.set_evaluations(cp.evaluations());
  state.set_paper_evaluations(cp.paper_evaluations());
  state.set_environment_steps(cp.environment_steps());
  const std::string state_digest = hex(sha256(state.SerializeAsString()), 8);
  std::printf("experiment: %s\n", cp.config().name().c_str());
  std::printf("task: %s (genotype %d, descriptor %d)\n", e.spec.name.c_str(), e.spec.genotype_dim,
              e.spec.descriptor_dim);
  std::printf("archive: %s, %d cells\n", cp.config().archive().has_grid() ? "grid" : "cvt",
              e.archive->cells());
  std::printf("epoch: %u\ngeneration: %llu\nevaluations: %llu\n", cp.epoch(),
              static_cast<unsigned long long>(cp.generation()),
              static_cast<unsigned long long>(cp.evaluations()));
  if (e.spec.episode_length > 0)
    std::printf("environment steps: %llu\n", static_cast<unsigned long long>(cp.environment_steps()));
  std::printf("filled: %d\ncoverage: %.4f\nqd_score: %.10g\nmax_fitness: %.10g\n", m.filled,
              m.coverage, m.qd_score, m.max_fitness);
  if (cp.corrected_repeats() > 0)
    std::printf("corrected: medians of %u re-evaluations per elite\n", cp.corrected_repeats());
  std::printf("digest: %s\nstate digest: %s\n", digest.c_str(), state_digest.c_str());
  return 0;
}

// --- export ------------------------------------------------------------------------------

// Column names of an export: cell, fitness, descriptor_0.., [genotype_0..].
std::vector<std::string> export_columns(const Archive& archive, bool genotypes) {
  std::vector<std::string> cols = {"cell", "fitness"};
  for (int k = 0; k < archive.descriptor_dim(); ++k) cols.push_back("descriptor_" + std::to_string(k));
  if (genotypes)
    for (int k = 0; k < archive.genotype_dim(); ++k) cols.push_back("genotype_" + std::to_string(k));
  return cols;
}

void check_stream(const std::ostream& out, const std::string& path) {
  if (!out) throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
}

// One row per filled cell in ascending cell order. Doubles with 17 significant digits and
// floats with 9, so every value reads back bit for bit.
void write_csv(const Archive& archive, bool genotypes, std::ostream& out) {
  const std::vector<std::string> cols = export_columns(archive, genotypes);
  for (size_t i = 0; i < cols.size(); ++i) out << (i ? "," : "") << cols[i];
  out << "\n";
  char buf[40];
  for (int c : archive.filled_cells()) {
    out << c;
    std::snprintf(buf, sizeof buf, ",%.17g", archive.fitness()[c]);
    out << buf;
    for (int k = 0; k < archive.descriptor_dim(); ++k) {
      std::snprintf(buf, sizeof buf, ",%.17g", archive.descriptors()(k, c));
      out << buf;
    }
    if (genotypes)
      for (int k = 0; k < archive.genotype_dim(); ++k) {
        std::snprintf(buf, sizeof buf, ",%.9g", static_cast<double>(archive.genotypes()(k, c)));
        out << buf;
      }
    out << "\n";
  }
}

void put_le64(std::ostream& out, double v) {
  uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  char b[8];
  for (int i = 0; i < 8; ++i) b[i] = static_cast<char>((bits >> (8 * i)) & 0xFF);
  out.write(b, 8);
}

// NumPy .npy version 1.0: one little-endian float64 matrix, filled x columns, C order,
// columns as in the CSV (the cell index is exact in a double).
void write_npy(const Archive& archive, bool genotypes, std::ostream& out) {
  const std::vector<int> cells = archive.filled_cells();
  const size_t ncols = export_columns(archive, genotypes).size();
  std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': (" + std::to_string(cells.size()) +
                       ", " + std::to_string(ncols) + "), }";
  const size_t preamble = 10;  // magic (6) + version (2) + header length (2)
  while ((preamble + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  out.write("\x93NUMPY\x01\x00", 8);
  const uint16_t hlen = static_cast<uint16_t>(header.size());
  const char len[2] = {static_cast<char>(hlen & 0xFF), static_cast<char>(hlen >> 8)};
  out.write(len, 2);
  out << header;
  for (int c : cells) {
    put_le64(out, c);
    put_le64(out, archive.fitness()[c]);
    for (int k = 0; k < archive.descriptor_dim(); ++k) put_le64(out, archive.descriptors()(k, c));
    if (genotypes)
      for (int k = 0; k < archive.genotype_dim(); ++k) put_le64(out, archive.genotypes()(k, c));
  }
}

int export_archive(const std::string& path, const CommandLine& cli) {
  const std::string format = cli.get("format", "csv");
  if (format != "csv" && format != "npy") throw ConfigError("--format: expected csv or npy, got '" + format + "'");
  const checkpoint::Checkpoint cp = read_checkpoint(path);
  const Experiment e = Experiment::resume(cp, config::ExperimentConfig());
  const bool genotypes = cli.has("genotypes");
  const std::string out_path = cli.get("out", "archive." + format);
  if (out_path == "-") {
    if (format == "npy") throw ConfigError("--out -: npy is binary; give a file name");
    write_csv(*e.archive, genotypes, std::cout);
    std::cout.flush();
    check_stream(std::cout, "stdout");
    return 0;
  }
  std::ofstream out(out_path, std::ios::binary | std::ios::trunc);
  if (!out) throw ConfigError("--out: cannot create " + out_path + ": " + std::strerror(errno));
  if (format == "csv") write_csv(*e.archive, genotypes, out);
  else write_npy(*e.archive, genotypes, out);
  out.close();
  check_stream(out, out_path);
  const std::vector<std::string> cols = export_columns(*e.archive, genotypes);
  std::printf("%s: %d rows x %zu columns (%s", out_path.c_str(), e.archive->filled(), cols.size(),
              cols[0].c_str());
  for (size_t i = 1; i < cols.size() && i < 4; ++i) std::printf(", %s", cols[i].c_str());
  std::printf("%s)\n", cols.size() > 4 ? ", ..." : "");
  return 0;
}

// --- plots -------------------------------------------------------------------------------

int plot(const std::string& path, const std::string& png) {
  const checkpoint::Checkpoint cp = read_checkpoint(path);
  const Experiment e = Experiment::resume(cp, config::ExperimentConfig());
  plot_archive(*e.archive, e.spec, cp.config().name(), png);
  std::printf("%s\n", png.c_str());
  return 0;
}

int curves(const std::string& csv, const std::string& png) {
  plot_curves(csv, png);
  std::printf("%s\n", png.c_str());
  return 0;
}

int qd_archive(int argc, char** argv) {
  CommandLine cli(
      "qd-archive",
      "info CHECKPOINT | export CHECKPOINT [--format csv|npy] [--genotypes] [--out FILE] |\n"
      "       plot CHECKPOINT [--out PNG] | curves METRICS_CSV [--out PNG]",
      "Inspects the archive stored in a qdfleet checkpoint, and a run's metrics.csv.\n"
      "  info    task, cells, filled, metrics and a bit-exact digest of the archive\n"
      "  export  one row per filled cell, ascending cell index: columns cell, fitness,\n"
      "          descriptor_0.., and with --genotypes genotype_0..\n"
      "          csv: a header line, values that read back bit for bit\n"
      "               (pandas.read_csv(FILE), numpy.loadtxt(FILE, delimiter=',', skiprows=1));\n"
      "          npy: one float64 matrix of the same columns (numpy.load(FILE))\n"
      "  plot    fitness picture: 2-D grids as squares, 2-D CVT as Voronoi cells,\n"
      "          1-D and 3-D to 6-D descriptors as nested grids; colour bar and axes\n"
      "  curves  coverage, QD score and max fitness against evaluations and time,\n"
      "          from the metrics.csv that qd-run and qd-master write",
      {{"out", "FILE", "output file (default archive.png for plot, curves.png for curves, archive.csv or "
                       "archive.npy for export; '-' writes CSV to stdout)"},
       {"format", "csv|npy", "export format (default csv)"},
       {"genotypes", "", "export: include the genotype columns"},
       {"plugin", "LIB", "the task plugin of a checkpoint whose task is a plugin's (as the run had it)", true}});
  if (!cli.parse(argc, argv)) return 0;
  load_task_plugins(cli.all("plugin"));
  const auto& pos = cli.positionals();
  if (pos.size() == 2 && pos[0] == "info") return info(pos[1]);
  if (pos.size() == 2 && pos[0] == "export") return export_archive(pos[1], cli);
  if (pos.size() == 2 && pos[0] == "plot") return plot(pos[1], cli.get("out", "archive.png"));
  if (pos.size() == 2 && pos[0] == "curves") return curves(pos[1], cli.get("out", "curves.png"));
  throw ConfigError(
      "expected 'info CHECKPOINT', 'export CHECKPOINT', 'plot CHECKPOINT' or 'curves METRICS_CSV' "
      "(see qd-archive --help)");
}

}  // namespace

int main(int argc, char** argv) { return run_cli("qd-archive", qd_archive, argc, argv); }
