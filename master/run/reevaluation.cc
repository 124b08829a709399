#include "master/run/reevaluation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "common/config_error.h"
#include "common/durable_file.h"
#include "common/rng.h"
#include "master/run/json.h"

namespace qdfleet {

namespace {

// Whether re-evaluated elite `e` is the elite of its corrected cell.
bool kept_in(const Archive& corrected, const Eigen::MatrixXf& original_genotypes,
             const CorrectedElite& e) {
  return e.valid_evaluations > 0 && corrected.is_filled(e.cell) &&
         corrected.fitness()[e.cell] == e.fitness &&
         corrected.genotypes().col(e.cell) == original_genotypes.col(e.original_cell);
}

}  // namespace

double median_of(std::vector<double>& values) {
  if (values.empty()) throw std::invalid_argument("median_of: no values");
  const size_t n = values.size(), mid = n / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid), values.end());
  const double upper = values[mid];
  if (n % 2 == 1) return upper;
  const double lower = *std::max_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid));
  // lower + (upper - lower) / 2: exact when the two are equal, no overflow.
  return lower + (upper - lower) * 0.5;
}

ReevaluationEmitter::ReevaluationEmitter(const Archive& original, int repeats,
                                         int elites_per_generation)
    : repeats_(repeats), per_generation_(elites_per_generation) {
  if (repeats < 1) throw std::invalid_argument("ReevaluationEmitter: repeats < 1");
  if (elites_per_generation < 1)
    throw std::invalid_argument("ReevaluationEmitter: elites_per_generation < 1");
  const std::vector<int> cells = original.filled_cells();
  const int n = static_cast<int>(cells.size());
  genotypes_.resize(original.genotype_dim(), n);
  elites_.resize(n);
  for (int e = 0; e < n; ++e) {
    genotypes_.col(e) = original.genotypes().col(cells[e]);
    elites_[e].original_cell = cells[e];
    elites_[e].original_fitness = original.fitness()[cells[e]];
  }
}

uint64_t ReevaluationEmitter::generations() const {
  return (static_cast<uint64_t>(elites_.size()) + per_generation_ - 1) / per_generation_;
}

CandidateBatch ReevaluationEmitter::do_ask(uint64_t generation, const Archive& /*archive*/) {
  CandidateBatch batch(static_cast<int>(genotypes_.rows()));
  const uint64_t first = generation * static_cast<uint64_t>(per_generation_);
  const uint64_t end = std::min<uint64_t>(first + per_generation_, elites_.size());
  for (uint64_t e = first; e < end; ++e) {
    const int base = batch.add_base(genotypes_.col(static_cast<Eigen::Index>(e)));
    for (int r = 0; r < repeats_; ++r) batch.add_candidate(base);
  }
  return batch;
}

InsertStats ReevaluationEmitter::do_tell(uint64_t generation, const CandidateBatch& candidates,
                                         const Evaluations& evaluations, Archive& archive) {
  const uint64_t first = generation * static_cast<uint64_t>(per_generation_);
  const int d = archive.descriptor_dim();
  const int n = candidates.size();
  // Base b of this generation is elite first + b; ask() put its R candidates at
  // [b R, (b + 1) R), and a budget cut only shortens the tail.

  std::vector<int> offered;  // elites with at least one valid evaluation
  for (int b = 0; b < candidates.bases(); ++b) {
    CorrectedElite& elite = elites_.at(first + static_cast<uint64_t>(b));
    std::vector<int> good;
    for (int i = b * repeats_; i < std::min(n, (b + 1) * repeats_); ++i) {
      bool ok = evaluations.valid[i] != 0 && std::isfinite(evaluations.fitness[i]);
      for (int k = 0; ok && k < d; ++k) ok = std::isfinite(evaluations.descriptors(k, i));
      if (ok) good.push_back(i);
    }
    // Candidates the budget cut off count as invalid too (never the case in a full run).
    invalid_ += static_cast<uint64_t>(repeats_ - static_cast<int>(good.size()));
    elite.valid_evaluations = static_cast<int>(good.size());
    elite.descriptor = Eigen::VectorXd::Zero(d);
    elite.cell = -1;
    if (good.empty()) continue;
    scratch_.resize(good.size());
    for (size_t j = 0; j < good.size(); ++j) scratch_[j] = evaluations.fitness[good[j]];
    elite.fitness = median_of(scratch_);
    for (int k = 0; k < d; ++k) {
      for (size_t j = 0; j < good.size(); ++j) scratch_[j] = evaluations.descriptors(k, good[j]);
      elite.descriptor[k] = median_of(scratch_);
    }
    elite.cell = archive.locator().locate(elite.descriptor.data());
    offered.push_back(b);
  }

  EvaluatedBatch batch;
  const int m = static_cast<int>(offered.size());
  batch.genotypes.resize(genotypes_.rows(), m);
  batch.fitness.resize(m);
  batch.descriptors.resize(d, m);
  batch.valid.assign(m, 1);
  for (int j = 0; j < m; ++j) {
    const uint64_t e = first + static_cast<uint64_t>(offered[j]);
    batch.genotypes.col(j) = genotypes_.col(static_cast<Eigen::Index>(e));
    batch.fitness[j] = elites_[e].fitness;
    batch.descriptors.col(j) = elites_[e].descriptor;
  }
  // Generations go in ascending elite order and a later elite replaces an earlier one only
  // when strictly better, so inserting generation by generation gives the archive a single
  // batch of all corrected elites would give (per cell the best, ties to the lowest index).
  InsertStats stats = archive.add(batch);
  stats.offered = static_cast<int>(candidates.bases());
  stats.rejected_invalid += static_cast<int>(candidates.bases()) - m;
  return stats;
}

Reevaluation make_reevaluation(std::string checkpoint_path, checkpoint::Checkpoint source,
                               Experiment original, int repeats, int candidates_per_generation) {
  if (repeats < 1 || repeats > kMaxReevaluations)
    throw ConfigError("--reevaluate: expected R in [1, " + std::to_string(kMaxReevaluations) +
                      "], got " + std::to_string(repeats));
  if (original.archive->filled() == 0)
    throw ConfigError("--reevaluate: " + checkpoint_path + " holds no elites to re-evaluate");
  Reevaluation r;
  r.checkpoint_path = std::move(checkpoint_path);
  r.source = std::move(source);
  r.original = std::move(original);

  Experiment& e = r.experiment;
  e.config = r.original.config;
  e.spec = r.original.spec;
  // Episode seeds of generation k are derive_key(seed', kEpisode, k) with this seed', a stream
  // no seed of the original run (seed -> kEpisode -> generation) comes from.
  e.config.set_seed(derive_key(r.original.config.seed(), static_cast<uint64_t>(Stream::kReevaluation)));
  e.config.mutable_scheduler()->set_mode(config::SchedulerConfig::SYNCHRONOUS);
  e.config.mutable_output()->set_checkpoint_every(0);
  const int elites = r.original.archive->filled();
  const int per_generation = std::max(1, candidates_per_generation / repeats);
  auto emitter = std::make_unique<ReevaluationEmitter>(*r.original.archive, repeats, per_generation);
  r.emitter = emitter.get();
  e.config.mutable_budget()->set_max_evaluations(static_cast<uint64_t>(elites) *
                                                 static_cast<uint64_t>(repeats));
  e.config.mutable_budget()->set_max_generations(emitter->generations());
  e.config.mutable_budget()->set_max_environment_steps(0);  // every re-evaluation runs
  e.emitter = std::move(emitter);
  // The same cells: the original's locator (grid or stored CVT centroids), shared.
  e.archive = std::make_unique<Archive>(r.original.archive->locator_ptr(), e.spec.genotype_dim);
  e.setup_seconds = r.original.setup_seconds;
  return r;
}

double archive_loss_percent(const Metrics& original, const Metrics& corrected) {
  if (original.qd_score == 0) return std::numeric_limits<double>::quiet_NaN();
  return 100.0 * (original.qd_score - corrected.qd_score) / original.qd_score;
}

ReevaluationReport reevaluation_report(const Reevaluation& r) {
  ReevaluationReport rep;
  const double offset = r.original.spec.qd_offset;
  const Archive& corrected = *r.experiment.archive;
  rep.repeats = r.emitter->repeats();
  rep.elites = r.emitter->elites();
  rep.original = compute_metrics(*r.original.archive, offset);
  rep.corrected = compute_metrics(corrected, offset);
  rep.archive_loss_percent = archive_loss_percent(rep.original, rep.corrected);
  rep.invalid_evaluations = r.emitter->invalid_evaluations();
  const Eigen::MatrixXf& genotypes = r.original.archive->genotypes();
  for (const CorrectedElite& e : r.emitter->results()) {
    if (e.valid_evaluations == 0) {
      ++rep.elites_dropped;
      continue;
    }
    if (e.cell != e.original_cell) ++rep.elites_moved;
    if (!kept_in(corrected, genotypes, e)) ++rep.elites_displaced;
  }
  return rep;
}

std::string reevaluation_json(const ReevaluationReport& rep, const RunSummary& s) {
  // An interrupted re-evaluation has corrected only some elites: no corrected results.
  const auto corrected = [&](double x) { return s.completed ? json_number(x) : "null"; };
  std::ostringstream os;
  os << "{\"reevaluations\":" << rep.repeats << ",\"elites\":" << rep.elites
     << ",\"evaluations\":" << s.evaluations << ",\"generations\":" << s.generations
     << ",\"wall_s\":" << json_number(s.wall_s) << ",\"setup_s\":" << json_number(s.setup_s)
     << ",\"eval_per_s\":" << json_number(s.eval_per_s)
     << ",\"original_coverage\":" << json_number(rep.original.coverage)
     << ",\"original_qd_score\":" << json_number(rep.original.qd_score)
     << ",\"original_max_fitness\":" << json_number(rep.original.max_fitness)
     << ",\"original_filled\":" << rep.original.filled
     << ",\"corrected_coverage\":" << corrected(rep.corrected.coverage)
     << ",\"corrected_qd_score\":" << corrected(rep.corrected.qd_score)
     << ",\"corrected_max_fitness\":" << corrected(rep.corrected.max_fitness)
     << ",\"corrected_filled\":" << corrected(rep.corrected.filled)
     << ",\"archive_loss_percent\":" << corrected(rep.archive_loss_percent)
     << ",\"elites_dropped\":" << corrected(rep.elites_dropped)
     << ",\"elites_moved\":" << corrected(rep.elites_moved)
     << ",\"elites_displaced\":" << corrected(rep.elites_displaced)
     << ",\"invalid_evaluations\":" << rep.invalid_evaluations
     << ",\"completed\":" << (s.completed ? "true" : "false")
     << ",\"units_reissued\":" << s.units_reissued << ",\"results_duplicate\":" << s.results_duplicate
     << ",\"quarantined\":" << s.quarantined << ",\"rejected\":" << json_counts(s.rejected) << "}";
  return os.str();
}

checkpoint::Checkpoint corrected_checkpoint(const Reevaluation& r) {
  checkpoint::Checkpoint cp = r.source;
  *cp.mutable_archive() = r.experiment.to_checkpoint().archive();
  cp.set_corrected_repeats(static_cast<uint32_t>(r.emitter->repeats()));
  return cp;
}

void write_corrected_elites_csv(const Reevaluation& r, const std::string& path) {
  std::ostringstream out;
  const Archive& corrected = *r.experiment.archive;
  const Eigen::MatrixXf& genotypes = r.original.archive->genotypes();
  const int d = corrected.descriptor_dim();
  out << "original_cell,original_fitness,valid_evaluations,median_fitness";
  for (int k = 0; k < d; ++k) out << ",median_descriptor_" << k;
  out << ",corrected_cell,kept\n";
  char buf[64];
  for (const CorrectedElite& e : r.emitter->results()) {
    out << e.original_cell;
    std::snprintf(buf, sizeof buf, ",%.17g,%d,", e.original_fitness, e.valid_evaluations);
    out << buf;
    if (e.valid_evaluations == 0) {
      for (int k = 0; k < d; ++k) out << ",";
      out << ",,0\n";
      continue;
    }
    std::snprintf(buf, sizeof buf, "%.17g", e.fitness);
    out << buf;
    for (int k = 0; k < d; ++k) {
      std::snprintf(buf, sizeof buf, ",%.17g", e.descriptor[k]);
      out << buf;
    }
    out << "," << e.cell << "," << (kept_in(corrected, genotypes, e) ? 1 : 0) << "\n";
  }
  write_file_atomically(path, out.str());
}

}  // namespace qdfleet
