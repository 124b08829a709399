// qd-archive: inspect a checkpoint's archive.
//   qd-archive info CHECKPOINT   task, cells, filled, metrics and a digest of the archive
//   qd-archive plot CHECKPOINT --out archive.png
// The digest covers cells, fitness, descriptors and genotypes bit for bit, so two runs
// produced the same archive exactly when their digests are equal.
#include <cstdio>
#include <cstring>
#include <iostream>

#include "archive_plot.h"
#include "checkpoint.h"
#include "cli.h"
#include "config_error.h"
#include "experiment.h"
#include "metrics.h"
#include "rng.h"

using namespace qdfleet;

namespace {

uint64_t digest_bytes(uint64_t h, const void* data, size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) h = mix64(h ^ p[i]) + i;
  return h;
}

template <class Field>
uint64_t digest_field(uint64_t h, const Field& f) {
  return f.empty() ? h : digest_bytes(h, f.data(), sizeof(f.Get(0)) * static_cast<size_t>(f.size()));
}

int info(const std::string& path) {
  const checkpoint::Checkpoint cp = read_checkpoint(path);
  const Experiment e = Experiment::resume(cp, config::ExperimentConfig());
  const Metrics m = compute_metrics(*e.archive, e.spec.qd_offset);
  const checkpoint::Archive& a = cp.archive();
  uint64_t h = 0x51D5EEDULL;
  h = digest_field(h, a.filled_cells());
  h = digest_field(h, a.fitness());
  h = digest_field(h, a.descriptors());
  h = digest_field(h, a.genotypes());
  std::printf("experiment: %s\n", cp.config().name().c_str());
  std::printf("task: %s (genotype %d, descriptor %d)\n", e.spec.name.c_str(), e.spec.genotype_dim,
              e.spec.descriptor_dim);
  std::printf("archive: %s, %d cells\n", cp.config().archive().has_grid() ? "grid" : "cvt",
              e.archive->cells());
  std::printf("epoch: %u\ngeneration: %llu\nevaluations: %llu\n", cp.epoch(),
              static_cast<unsigned long long>(cp.generation()),
              static_cast<unsigned long long>(cp.evaluations()));
  std::printf("filled: %d\ncoverage: %.4f\nqd_score: %.10g\nmax_fitness: %.10g\n", m.filled,
              m.coverage, m.qd_score, m.max_fitness);
  std::printf("digest: %016llx\n", static_cast<unsigned long long>(h));
  return 0;
}

int plot(const std::string& path, const std::string& png) {
  const checkpoint::Checkpoint cp = read_checkpoint(path);
  const Experiment e = Experiment::resume(cp, config::ExperimentConfig());
  plot_archive(*e.archive, e.spec, cp.config().name(), png);
  std::printf("%s\n", png.c_str());
  return 0;
}

int qd_archive(int argc, char** argv) {
  CommandLine cli("qd-archive", "info CHECKPOINT | plot CHECKPOINT [--out PNG]",
                  "Inspects the archive stored in a qdfleet checkpoint.\n"
                  "  info   task, cells, filled, metrics and a bit-exact digest of the archive\n"
                  "  plot   fitness heatmap of a 2-D archive (grid squares or CVT cells)",
                  {{"out", "PNG", "output file of plot (default archive.png)"}});
  if (!cli.parse(argc, argv)) return 0;
  const auto& pos = cli.positionals();
  if (pos.size() == 2 && pos[0] == "info") return info(pos[1]);
  if (pos.size() == 2 && pos[0] == "plot") return plot(pos[1], cli.get("out", "archive.png"));
  throw ConfigError("expected 'info CHECKPOINT' or 'plot CHECKPOINT' (see qd-archive --help)");
}

}  // namespace

int main(int argc, char** argv) { return run_cli("qd-archive", qd_archive, argc, argv); }
