#include "master/emitters/memes.h"

#include <cmath>

#include "common/config_error.h"
#include "common/rng.h"

namespace qdfleet {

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
  const int explorers =
      static_cast<int>(std::lround(config.explore_proportion() * static_cast<double>(members_.size())));
  for (int e = 0; e < explorers; ++e) members_[e].explore = true;
}

CandidateBatch MemesEmitter::do_ask(uint64_t generation, const Archive& /*archive*/) {
  CandidateBatch batch(spec_.genotype_dim);
  for (const EsMember& m : members_) append_es_step(batch, m.es, generation, true);
  return batch;
}

InsertStats MemesEmitter::do_tell(uint64_t generation, const CandidateBatch& candidates,
                                  const Evaluations& evaluations, Archive& archive) {
  const int n = evaluations.size();
  const int g = group_size();
  const int emitters = static_cast<int>(members_.size());

  // Offers: every mean, and with offer_samples every sample, in one batch insertion.
  std::vector<int> offered, owner;
  for (int e = 0; e < emitters; ++e) {
    const int end = std::min(n, (e + 1) * g);
    for (int i = e * g; i < (config_.offer_samples() ? end : std::min(end, e * g + 1)); ++i) {
      offered.push_back(i);
      owner.push_back(e);
    }
  }
  const EvaluatedBatch offers_batch = offers(candidates, evaluations, offered);
  std::vector<uint8_t> entered;
  const InsertStats stats = archive.add(offers_batch, &entered);
  std::vector<uint8_t> improved(emitters, 0);
  for (size_t j = 0; j < offered.size(); ++j) improved[owner[j]] |= entered[j];
  for (int e = 0; e < emitters && e * g < n; ++e) {
    EsMember& m = members_[e];
    m.evaluated = true;
    m.valid = evaluations.valid[e * g] != 0;
    m.fitness = evaluations.fitness[e * g];
    m.descriptor = evaluations.descriptors.col(e * g);
  }

  // Novelty: the offers join the FIFO, then every explorer's samples are scored in one query.
  const int pop = g - 1;
  Eigen::VectorXd novelty;
  {
    const NoveltyTimer timer(*this);
    novelty_.add(offers_batch.descriptors, offers_batch.valid);
    std::vector<int> explorers;
    for (int e = 0; e < emitters; ++e)
      if (members_[e].explore && (e + 1) * g <= n) explorers.push_back(e);
    Eigen::MatrixXd queries(spec_.descriptor_dim, static_cast<Eigen::Index>(explorers.size()) * pop);
    for (size_t j = 0; j < explorers.size(); ++j)
      queries.middleCols(static_cast<Eigen::Index>(j) * pop, pop) =
          evaluations.descriptors.middleCols(explorers[j] * g + 1, pop);
    if (!explorers.empty()) novelty = novelty_.score(queries, archive);
  }

  size_t next_explorer = 0;
  for (int e = 0; e < emitters; ++e) {
    EsMember& m = members_[e];
    if ((e + 1) * g > n) break;  // the budget cut this emitter's samples: no step
    const std::vector<uint8_t> valid(evaluations.valid.begin() + e * g + 1,
                                     evaluations.valid.begin() + (e + 1) * g);
    const Eigen::VectorXd objective =
        m.explore ? Eigen::VectorXd(novelty.segment(static_cast<Eigen::Index>(next_explorer++) * pop, pop))
                  : Eigen::VectorXd(evaluations.fitness.segment(e * g + 1, pop));
    es_step(m, generation, objective, valid, spec_);
    m.stale = improved[e] ? 0 : m.stale + 1;
    if (m.stale > static_cast<int>(config_.max_stale()) && archive.filled() > 0) {
      Rng rng(derive_key(seed_, static_cast<uint64_t>(Stream::kEs), generation, static_cast<uint64_t>(e), 2));
      const int cell = archive.sample_cells(1, rng).front();
      m.es.restart(archive.genotypes().col(cell));
      m.stale = 0;
      m.evaluated = false;
      ++restarts_;
    }
  }
  return stats;
}

std::string MemesEmitter::save_state() const {
  checkpoint::EsEmitterState s;
  save_members(members_, &s);
  novelty_.save(s.mutable_novelty());
  return s.SerializeAsString();
}

void MemesEmitter::load_state(const std::string& state) {
  checkpoint::EsEmitterState s;
  if (!s.ParseFromString(state)) throw ConfigError("checkpoint: unreadable MEMES state");
  load_members(s, members_);
  novelty_.load(s.novelty());
}

}  // namespace qdfleet
