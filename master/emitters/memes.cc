#include "master/emitters/memes.h"

#include <cmath>
#include <map>

#include "common/config_error.h"
#include "common/rng.h"

namespace qdfleet {

EmitterFootprint MemesEmitter::footprint(const Config& m, const TaskSpec& spec) {
  return es_footprint(m.emitters(), es_parameters(m.es(), kDefaultPopulation).population, m.novelty(), spec);
}

void MemesEmitter::validate(const Config& m, const std::string& where) {
  validate_es_parameters(m.es(), where + ".es");
  validate_novelty(m.novelty(), where + ".novelty");
  require(m.emitters() >= 1 && m.emitters() <= 4096, "config: " + where + ".emitters must be in [1, 4096]");
  require(m.explore_proportion() >= 0 && m.explore_proportion() <= 1,
          "config: " + where + ".explore_proportion must be in [0, 1]");
  const uint64_t population = static_cast<uint64_t>(es_parameters(m.es(), kDefaultPopulation).population);
  require(m.emitters() * (population + 1) <= 10000000,
          "config: " + where + ": emitters * (population + 1) must be <= 1e7 evaluations a generation");
}

MemesEmitter::MemesEmitter(const Config& config, const TaskSpec& spec, uint64_t seed)
    : config_(config),
      spec_(spec),
      seed_(seed),
      members_(make_members(static_cast<int>(config.emitters()),
                            es_parameters(config.es(), kDefaultPopulation), spec, seed)),
      novelty_(config.novelty(), spec.descriptor_dim) {
  const int explorers = static_cast<int>(
      std::floor(config.explore_proportion() * static_cast<double>(members_.size())));
  for (int e = 0; e < explorers; ++e) members_[e].explore = true;
}

std::vector<MemesEmitter::Group> MemesEmitter::layout() const {
  std::vector<Group> groups(members_.size());
  int next = 0;
  for (size_t e = 0; e < members_.size(); ++e) {
    groups[e].first = next;
    groups[e].with_mean = !members_[e].restarted;
    next += members_[e].es.population() + (groups[e].with_mean ? 1 : 0);
  }
  return groups;
}

int MemesEmitter::counted_evaluations(const CandidateBatch& candidates) const {
  // The MEMES reference counts the samples only; MEMES-all counts its whole batch.
  if (config_.offer_samples()) return candidates.size();
  int means = 0;
  for (const Group& g : layout()) means += g.with_mean && g.first < candidates.size();
  return candidates.size() - means;
}

CandidateBatch MemesEmitter::do_ask(uint64_t generation, const Archive& /*archive*/) {
  CandidateBatch batch(spec_.genotype_dim);
  for (const EsMember& m : members_) append_es_step(batch, m.es, generation, !m.restarted);
  return batch;
}

std::vector<uint8_t> MemesEmitter::enter_mean_archive(const EvaluatedBatch& means,
                                                       const Archive& archive) {
  // Batch insertion into a fitness-only archive: per cell the best mean of the batch
  // (ties: the lower index), entering if the cell is empty or strictly worse.
  std::map<int, int> best_of_cell;
  for (int j = 0; j < means.size(); ++j) {
    if (!means.valid[j] || !std::isfinite(means.fitness[j]) || !means.descriptors.col(j).allFinite())
      continue;
    const int cell = archive.locator().locate(means.descriptors.col(j).data());
    const auto [it, added] = best_of_cell.emplace(cell, j);
    if (!added && means.fitness[j] > means.fitness[it->second]) it->second = j;
  }
  std::vector<uint8_t> entered(static_cast<size_t>(means.size()), 0);
  for (const auto& [cell, j] : best_of_cell) {
    const auto old = mean_best_.find(cell);
    if (old != mean_best_.end() && !(means.fitness[j] > old->second)) continue;
    mean_best_[cell] = means.fitness[j];
    entered[static_cast<size_t>(j)] = 1;
  }
  return entered;
}

InsertStats MemesEmitter::do_tell(uint64_t generation, const CandidateBatch& candidates,
                                  const Evaluations& evaluations, Archive& archive) {
  const int n = evaluations.size();
  const int emitters = static_cast<int>(members_.size());
  const int pop = members_.front().es.population();
  const std::vector<Group> groups = layout();
  auto samples_first = [&](int e) { return groups[e].first + (groups[e].with_mean ? 1 : 0); };

  InsertStats stats;
  if (config_.offer_samples()) {
    // MEMES-all: the samples enter first, as in the reference.
    std::vector<int> samples;
    for (int e = 0; e < emitters; ++e)
      for (int i = samples_first(e); i < std::min(n, samples_first(e) + pop); ++i) samples.push_back(i);
    stats += archive.add(offers(candidates, evaluations, samples));
  }
  std::vector<int> means, owner;
  for (int e = 0; e < emitters; ++e)
    if (groups[e].with_mean && groups[e].first < n) {
      means.push_back(groups[e].first);
      owner.push_back(e);
    }
  const EvaluatedBatch means_batch = offers(candidates, evaluations, means);
  std::vector<uint8_t> entered;
  stats += archive.add(means_batch, &entered);
  if (config_.offer_samples()) entered = enter_mean_archive(means_batch, archive);
  std::vector<uint8_t> improved(emitters, 0);
  for (size_t j = 0; j < means.size(); ++j) {
    improved[owner[j]] = entered[j];
    EsMember& m = members_[owner[j]];
    m.evaluated = true;
    m.valid = means_batch.valid[j] != 0;
    m.fitness = means_batch.fitness[j];
    m.descriptor = means_batch.descriptors.col(static_cast<Eigen::Index>(j));
  }

  // Novelty: the means join the FIFO, then every explorer's samples are scored in one query.
  std::vector<int> explorers;
  for (int e = 0; e < emitters; ++e)
    if (members_[e].explore && samples_first(e) + pop <= n) explorers.push_back(e);
  Eigen::VectorXd novelty;
  {
    const NoveltyTimer timer(*this);
    novelty_.add(means_batch.descriptors, means_batch.valid);
    Eigen::MatrixXd queries(spec_.descriptor_dim, static_cast<Eigen::Index>(explorers.size()) * pop);
    for (size_t j = 0; j < explorers.size(); ++j)
      queries.middleCols(static_cast<Eigen::Index>(j) * pop, pop) =
          evaluations.descriptors.middleCols(samples_first(explorers[j]), pop);
    if (!explorers.empty()) novelty = novelty_.score(queries, archive);
  }

  size_t next_explorer = 0;
  for (int e = 0; e < emitters; ++e) {
    EsMember& m = members_[e];
    const int first = samples_first(e);
    if (first + pop > n) break;  // the budget cut this emitter's samples: no step
    const std::vector<uint8_t> valid(evaluations.valid.begin() + first,
                                     evaluations.valid.begin() + first + pop);
    const Eigen::VectorXd objective =
        m.explore ? Eigen::VectorXd(novelty.segment(static_cast<Eigen::Index>(next_explorer++) * pop, pop))
                  : Eigen::VectorXd(evaluations.fitness.segment(first, pop));
    // A restarted emitter offered no mean: its counter waits for its first new mean.
    if (groups[e].with_mean) m.stale = improved[e] ? 0 : m.stale + 1;
    es_step(m, generation, objective, valid, spec_);
    if (m.stale > static_cast<int>(config_.max_stale()) && archive.filled() > 0) {
      Rng rng(derive_key(seed_, static_cast<uint64_t>(Stream::kEs), generation, static_cast<uint64_t>(e), 2));
      const int cell = archive.sample_cells(1, rng).front();
      restart_member(m, archive.genotypes().col(cell));
      m.stale = 0;
      ++restarts_;
    }
  }
  return stats;
}

std::string MemesEmitter::save_state() const {
  checkpoint::EsEmitterState s;
  save_members(members_, &s);
  novelty_.save(s.mutable_novelty());
  std::map<int, double> cells(mean_best_.begin(), mean_best_.end());  // a stable order
  for (const auto& [cell, fitness] : cells) {
    s.add_mean_cells(static_cast<uint32_t>(cell));
    s.add_mean_fitness(fitness);
  }
  return s.SerializeAsString();
}

void MemesEmitter::load_state(const std::string& state) {
  checkpoint::EsEmitterState s;
  if (!s.ParseFromString(state)) throw ConfigError("checkpoint: unreadable MEMES state");
  load_members(s, members_);
  novelty_.load(s.novelty());
  if (s.mean_cells_size() != s.mean_fitness_size())
    throw ConfigError("checkpoint: MEMES-all mean archive of inconsistent sizes");
  mean_best_.clear();
  for (int i = 0; i < s.mean_cells_size(); ++i) mean_best_[static_cast<int>(s.mean_cells(i))] = s.mean_fitness(i);
}

}  // namespace qdfleet
