#include "master/emitters/es_family.h"

#include <algorithm>
#include <cmath>

#include "common/config_error.h"
#include "common/rng.h"

namespace qdfleet {

namespace {

int meta_population(const config::EsFamily& c) {
  if (c.meta_population() > 0) return static_cast<int>(c.meta_population());
  return c.objective() == config::EsFamily::FITNESS ? 1 : 5;
}

double initial_weight(const config::EsFamily& c) {
  if (c.has_fitness_weight()) return c.fitness_weight();
  return c.objective() == config::EsFamily::ADAPTIVE ? 1.0 : 0.5;
}

}  // namespace

EmitterFootprint EsFamilyEmitter::footprint(const Config& f, const TaskSpec& spec) {
  return es_footprint(static_cast<uint64_t>(meta_population(f)),
                      es_parameters(f.es(), kDefaultPopulation).population, f.novelty(), spec);
}

void EsFamilyEmitter::validate(const Config& f, const std::string& where) {
  validate_es_parameters(f.es(), where + ".es");
  validate_novelty(f.novelty(), where + ".novelty");
  require(f.meta_population() <= 1000, "config: " + where + ".meta_population must be <= 1000");
  require(!f.has_fitness_weight() || (f.fitness_weight() >= 0 && f.fitness_weight() <= 1),
          "config: " + where + ".fitness_weight must be in [0, 1]");
  require(f.weight_step() >= 0 && f.weight_step() <= 1,
          "config: " + where + ".weight_step must be in [0, 1]");
  require(f.stagnation_generations() >= 1, "config: " + where + ".stagnation_generations must be >= 1");
}

EsFamilyEmitter::EsFamilyEmitter(const Config& config, const TaskSpec& spec, uint64_t seed)
    : config_(config),
      spec_(spec),
      seed_(seed),
      members_(make_members(meta_population(config), es_parameters(config.es(), kDefaultPopulation),
                            spec, seed)),
      novelty_(config.novelty(), spec.descriptor_dim),
      weight_(initial_weight(config)) {
  for (EsMember& m : members_) m.explore = config.objective() != config::EsFamily::FITNESS;
}

int EsFamilyEmitter::choose(uint64_t generation, const Archive& archive) {
  const int m = static_cast<int>(members_.size());
  if (m == 1) return 0;
  Rng rng(derive_key(seed_, static_cast<uint64_t>(Stream::kEs), generation, 3));
  Eigen::MatrixXd known(spec_.descriptor_dim, m);
  for (int i = 0; i < m; ++i) {
    if (!members_[i].valid || members_[i].descriptor.size() != spec_.descriptor_dim)
      return static_cast<int>(rng.index(static_cast<uint64_t>(m)));
    known.col(i) = members_[i].descriptor;
  }
  Eigen::VectorXd p;
  {
    const NoveltyTimer timer(*this);
    p = novelty_.score(known, archive);
  }
  const double total = p.sum();
  if (!(total > 0) || !std::isfinite(total)) return static_cast<int>(rng.index(static_cast<uint64_t>(m)));
  double u = rng.uniform() * total;
  for (int i = 0; i < m; ++i) {
    u -= p[i];
    if (u < 0) return i;
  }
  return m - 1;
}

int EsFamilyEmitter::counted_evaluations(const CandidateBatch& candidates) const {
  // The samples of the step; the means that lead the batch are not counted.
  return candidates.size() - std::min(candidates.size(), static_cast<int>(mean_members_.size()));
}

CandidateBatch EsFamilyEmitter::do_ask(uint64_t generation, const Archive& archive) {
  chosen_ = choose(generation, archive);
  CandidateBatch batch(spec_.genotype_dim);
  mean_members_.clear();
  for (int i = 0; i < static_cast<int>(members_.size()); ++i) {
    if (members_[i].evaluated) continue;
    mean_members_.push_back(i);
    batch.add_genotype(members_[i].es.mean());
  }
  append_es_step(batch, members_[chosen_].es, generation, false);
  return batch;
}

InsertStats EsFamilyEmitter::do_tell(uint64_t generation, const CandidateBatch& candidates,
                                     const Evaluations& evaluations, Archive& archive) {
  const int n = evaluations.size();
  const int means = std::min(n, static_cast<int>(mean_members_.size()));
  std::vector<int> offered;
  bool any_valid = false;
  double lowest = 0, highest = 0;  // of this generation's valid means
  for (int j = 0; j < means; ++j) {
    EsMember& m = members_[mean_members_[j]];
    m.evaluated = true;
    m.valid = evaluations.valid[j] != 0 && std::isfinite(evaluations.fitness[j]);
    m.fitness = evaluations.fitness[j];
    m.descriptor = evaluations.descriptors.col(j);
    offered.push_back(j);
    if (!m.valid) continue;
    lowest = any_valid ? std::min(lowest, m.fitness) : m.fitness;
    highest = any_valid ? std::max(highest, m.fitness) : m.fitness;
    any_valid = true;
  }
  const EvaluatedBatch offers_batch = offers(candidates, evaluations, offered);
  const InsertStats stats = archive.add(offers_batch);
  if (any_valid && !has_best_) {
    best_fitness_ = lowest;
    has_best_ = true;
  } else if (any_valid) {
    if (config_.objective() == config::EsFamily::ADAPTIVE) adapt_weight(highest);
    best_fitness_ = std::max(best_fitness_, highest);
  }

  EsMember& member = members_[chosen_];
  const int pop = member.es.population();
  const int first = static_cast<int>(mean_members_.size());
  const bool step = first + pop <= n;  // no step when the budget cut the samples
  Eigen::VectorXd novelty;
  {
    const NoveltyTimer timer(*this);
    novelty_.add(offers_batch.descriptors, offers_batch.valid);
    if (step && config_.objective() != config::EsFamily::FITNESS)
      novelty = novelty_.score(evaluations.descriptors.middleCols(first, pop), archive);
  }
  if (!step) return stats;
  const std::vector<uint8_t> valid(evaluations.valid.begin() + first,
                                   evaluations.valid.begin() + first + pop);
  const Eigen::VectorXd fitness = evaluations.fitness.segment(first, pop);
  Eigen::VectorXd objective;
  switch (config_.objective()) {
    case config::EsFamily::FITNESS: objective = fitness; break;
    case config::EsFamily::NOVELTY: objective = novelty; break;
    default:
      if (config_.weight_ranks())
        objective = weight_ * ranks_valid_first(fitness, valid).cast<double>() +
                    (1 - weight_) * ranks_valid_first(novelty, valid).cast<double>();
      else
        objective = weight_ * fitness + (1 - weight_) * novelty;
      break;
  }
  es_step(member, generation, objective, valid, spec_);
  return stats;
}

void EsFamilyEmitter::adapt_weight(double fitness) {
  stagnation_ = fitness <= best_fitness_ ? stagnation_ + 1 : 0;
  if (decreasing_) {
    decreasing_ = fitness < best_fitness_;
    stagnation_ = 0;
  } else if (stagnation_ > static_cast<int>(config_.stagnation_generations())) {
    decreasing_ = true;
    stagnation_ = 0;
  }
  weight_ = decreasing_ ? std::max(0.0, weight_ - config_.weight_step())
                        : std::min(1.0, weight_ + config_.weight_step());
}

std::string EsFamilyEmitter::save_state() const {
  checkpoint::EsEmitterState s;
  save_members(members_, &s);
  novelty_.save(s.mutable_novelty());
  s.set_fitness_weight(weight_);
  s.set_stagnation(static_cast<uint32_t>(stagnation_));
  s.set_has_best(has_best_);
  s.set_best_fitness(best_fitness_);
  s.set_decreasing(decreasing_);
  return s.SerializeAsString();
}

void EsFamilyEmitter::load_state(const std::string& state) {
  checkpoint::EsEmitterState s;
  if (!s.ParseFromString(state)) throw ConfigError("checkpoint: unreadable ES state");
  load_members(s, members_);
  novelty_.load(s.novelty());
  weight_ = s.fitness_weight();
  stagnation_ = static_cast<int>(s.stagnation());
  has_best_ = s.has_best();
  best_fitness_ = s.best_fitness();
  decreasing_ = s.decreasing();
}

}  // namespace qdfleet
