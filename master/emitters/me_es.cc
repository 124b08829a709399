#include "master/emitters/me_es.h"

#include <algorithm>
#include <numeric>
#include <vector>

#include "common/config_error.h"
#include "common/rng.h"

namespace qdfleet {

namespace {

// Indices of the entries whose score is at least the k-th highest (all when fewer than
// k), ascending: ties at the threshold all qualify, as in the reference.
std::vector<int> top_k(const std::vector<double>& score, int k) {
  std::vector<double> sorted = score;
  std::sort(sorted.begin(), sorted.end(), std::greater<double>());
  const double threshold = sorted[std::min<size_t>(static_cast<size_t>(k), sorted.size()) - 1];
  std::vector<int> out;
  for (size_t i = 0; i < score.size(); ++i)
    if (score[i] >= threshold) out.push_back(static_cast<int>(i));
  return out;
}

}  // namespace

EmitterFootprint MeEsEmitter::footprint(const Config& config, const TaskSpec& spec) {
  EmitterFootprint f = es_footprint(1, es_parameters(config.es(), kDefaultPopulation, kDefaultL2).population,
                                    config.novelty(), spec);
  f.state_bytes += config.recent() * sizeof(float) * static_cast<uint64_t>(spec.genotype_dim);  // recent elites
  return f;
}

void MeEsEmitter::validate(const Config& config, const std::string& where) {
  validate_es_parameters(config.es(), where + ".es");
  validate_novelty(config.novelty(), where + ".novelty");
  require(config.switch_every() >= 1, "config: " + where + ".switch_every must be >= 1");
  require(config.explore_elites() >= 1, "config: " + where + ".explore_elites must be >= 1");
  require(config.exploit_elites() >= 1, "config: " + where + ".exploit_elites must be >= 1");
  require(config.recent() >= 1 && config.recent() <= 10000,
          "config: " + where + ".recent must be in [1, 10000]");
}

MeEsEmitter::MeEsEmitter(const Config& config, const TaskSpec& spec, uint64_t seed)
    : config_(config),
      spec_(spec),
      seed_(seed),
      member_(std::move(make_members(1, es_parameters(config.es(), kDefaultPopulation, kDefaultL2),
                                     spec, seed)
                            .front())),
      novelty_(config.novelty(), spec.descriptor_dim) {
  member_.explore = explores_from(0);
}

bool MeEsEmitter::explores_from(uint64_t period_start) const {
  const uint64_t period = period_start / config_.switch_every();
  if (config_.schedule() == config::MeEs::RANDOM) {
    Rng coin(derive_key(seed_, static_cast<uint64_t>(Stream::kEs), period, 5));
    return coin.uniform() < 0.5;
  }
  return period % 2 == 0;
}

int MeEsEmitter::counted_evaluations(const CandidateBatch& candidates) const {
  // The samples (MEMES: 10,000 a generation); the offered mean is not counted.
  const int mean = !member_.restarted && candidates.size() > 0 ? 1 : 0;
  return candidates.size() - mean;
}

CandidateBatch MeEsEmitter::do_ask(uint64_t generation, const Archive& /*archive*/) {
  CandidateBatch batch(spec_.genotype_dim);
  append_es_step(batch, member_.es, generation, !member_.restarted);
  return batch;
}

Eigen::VectorXf MeEsEmitter::restart_point(uint64_t generation, bool explore,
                                            const Archive& archive) {
  Rng rng(derive_key(seed_, static_cast<uint64_t>(Stream::kEs), generation, 4));
  const std::vector<int>& cells = archive.selection_order();
  std::vector<double> score(cells.size());
  if (explore) {
    const NoveltyTimer timer(*this);
    Eigen::MatrixXd d(archive.descriptor_dim(), static_cast<Eigen::Index>(cells.size()));
    for (size_t j = 0; j < cells.size(); ++j)
      d.col(static_cast<Eigen::Index>(j)) = archive.descriptors().col(cells[j]);
    const Eigen::VectorXd novelty = novelty_.score(d, archive);
    for (size_t j = 0; j < cells.size(); ++j) score[j] = novelty[static_cast<Eigen::Index>(j)];
    const std::vector<int> best = top_k(score, static_cast<int>(config_.explore_elites()));
    return archive.genotypes().col(cells[best[rng.index(best.size())]]);
  }
  const int k = static_cast<int>(config_.exploit_elites());
  if (recent_.empty() || rng.uniform() < 0.5) {
    for (size_t j = 0; j < cells.size(); ++j) score[j] = archive.fitness()[cells[j]];
    const std::vector<int> best = top_k(score, k);
    return archive.genotypes().col(cells[best[rng.index(best.size())]]);
  }
  std::vector<double> fitness;
  for (const Recent& r : recent_) fitness.push_back(r.fitness);
  const std::vector<int> best = top_k(fitness, k);
  return recent_[static_cast<size_t>(best[rng.index(best.size())])].genotype;
}

InsertStats MeEsEmitter::do_tell(uint64_t generation, const CandidateBatch& candidates,
                                 const Evaluations& evaluations, Archive& archive) {
  const int n = evaluations.size();
  const bool with_mean = !member_.restarted;
  InsertStats stats;
  if (with_mean && n > 0) {
    const EvaluatedBatch mean = offers(candidates, evaluations, {0});
    std::vector<uint8_t> entered;
    stats = archive.add(mean, &entered);
    member_.evaluated = true;
    member_.valid = mean.valid[0] != 0;
    member_.fitness = mean.fitness[0];
    member_.descriptor = mean.descriptors.col(0);
    if (entered[0]) {
      recent_.push_back(Recent{mean.genotypes.col(0), mean.fitness[0]});
      if (recent_.size() > config_.recent()) recent_.pop_front();
    }
    const NoveltyTimer timer(*this);
    novelty_.add(mean.descriptors, mean.valid);
  }

  const int first = with_mean ? 1 : 0;
  const int pop = member_.es.population();
  if (first + pop <= n) {
    const std::vector<uint8_t> valid(evaluations.valid.begin() + first,
                                     evaluations.valid.begin() + first + pop);
    Eigen::VectorXd objective;
    if (member_.explore) {
      const NoveltyTimer timer(*this);
      objective = novelty_.score(evaluations.descriptors.middleCols(first, pop), archive);
    } else {
      objective = evaluations.fitness.segment(first, pop);
    }
    es_step(member_, generation, objective, valid, spec_);
  }

  // A new period: its mode, and a fresh start from an elite that suits it.
  const uint64_t next = generation + 1;
  if (next % config_.switch_every() == 0 && archive.filled() > 0) {
    member_.explore = explores_from(next);
    restart_member(member_, restart_point(next, member_.explore, archive));
  }
  return stats;
}

std::string MeEsEmitter::save_state() const {
  checkpoint::EsEmitterState s;
  save_members({member_}, &s);
  novelty_.save(s.mutable_novelty());
  for (const Recent& r : recent_) {
    checkpoint::RecentElite* e = s.add_recent();
    e->mutable_genotype()->Add(r.genotype.data(), r.genotype.data() + r.genotype.size());
    e->set_fitness(r.fitness);
  }
  return s.SerializeAsString();
}

void MeEsEmitter::load_state(const std::string& state) {
  checkpoint::EsEmitterState s;
  if (!s.ParseFromString(state)) throw ConfigError("checkpoint: unreadable ME-ES state");
  std::vector<EsMember> members{member_};
  load_members(s, members);
  member_ = std::move(members.front());
  novelty_.load(s.novelty());
  recent_.clear();
  for (const checkpoint::RecentElite& e : s.recent()) {
    if (e.genotype_size() != spec_.genotype_dim)
      throw ConfigError("checkpoint: ME-ES recent elite of the wrong size");
    recent_.push_back(
        Recent{Eigen::Map<const Eigen::VectorXf>(e.genotype().data(), e.genotype_size()), e.fitness()});
  }
}

}  // namespace qdfleet
