#include "master/emitters/me_es.h"


#include "common/config_error.h"

namespace qdfleet {

void MeEsEmitter::validate(const Config& config, const std::string& where) {
  validate_es_parameters(config.es(), where + ".es");
  validate_novelty(config.novelty(), where + ".novelty");
  require(config.switch_every() >= 1, "config: " + where + ".switch_every must be >= 1");
}

MeEsEmitter::MeEsEmitter(const Config& config, const TaskSpec& spec, uint64_t seed)
    : config_(config),
      spec_(spec),
      member_(std::move(
          make_members(1, es_parameters(config.es(), kDefaultPopulation), spec, seed).front())),
      novelty_(config.novelty(), spec.descriptor_dim) {}

bool MeEsEmitter::explores(uint64_t generation) const {
  return (generation / config_.switch_every()) % 2 == 1;
}

CandidateBatch MeEsEmitter::do_ask(uint64_t generation, const Archive& /*archive*/) {
  CandidateBatch batch(spec_.genotype_dim);
  append_es_step(batch, member_.es, generation, true);
  return batch;
}

InsertStats MeEsEmitter::do_tell(uint64_t generation, const CandidateBatch& candidates,
                                 const Evaluations& evaluations, Archive& archive) {
  const int n = evaluations.size();
  if (n == 0) return {};
  const EvaluatedBatch mean = offers(candidates, evaluations, {0});
  const InsertStats stats = archive.add(mean);
  member_.evaluated = true;
  member_.valid = mean.valid[0] != 0;
  member_.fitness = mean.fitness[0];
  member_.descriptor = mean.descriptors.col(0);
  member_.explore = explores(generation);

  const int pop = member_.es.population();
  const bool complete = 1 + pop <= n;
  Eigen::VectorXd objective;
  {
    const NoveltyTimer timer(*this);
    novelty_.add(mean.descriptors, mean.valid);
    if (complete && member_.explore)
      objective = novelty_.score(evaluations.descriptors.middleCols(1, pop), archive);
  }
  if (complete && !member_.explore) objective = evaluations.fitness.segment(1, pop);
  if (complete)
    es_step(member_, generation, objective,
            std::vector<uint8_t>(evaluations.valid.begin() + 1, evaluations.valid.begin() + 1 + pop),
            spec_);

  const bool next_explores = explores(generation + 1);
  if (next_explores != member_.explore && archive.filled() > 0) {
    // The switch: a fresh start from the elite that suits the next phase best.
    const std::vector<int>& cells = archive.selection_order();
    int best = cells.front();
    if (next_explores) {
      Eigen::MatrixXd d(archive.descriptor_dim(), static_cast<Eigen::Index>(cells.size()));
      for (size_t j = 0; j < cells.size(); ++j) d.col(static_cast<Eigen::Index>(j)) = archive.descriptors().col(cells[j]);
      const NoveltyTimer timer(*this);
      const Eigen::VectorXd nov = novelty_.score(d, archive);
      Eigen::Index arg = 0;
      nov.maxCoeff(&arg);
      best = cells[static_cast<size_t>(arg)];
    } else {
      for (int c : cells)
        if (archive.fitness()[c] > archive.fitness()[best]) best = c;
    }
    member_.es.restart(archive.genotypes().col(best));
    member_.evaluated = false;
    member_.explore = next_explores;
  }
  return stats;
}

std::string MeEsEmitter::save_state() const {
  checkpoint::EsEmitterState s;
  save_members({member_}, &s);
  novelty_.save(s.mutable_novelty());
  return s.SerializeAsString();
}

void MeEsEmitter::load_state(const std::string& state) {
  checkpoint::EsEmitterState s;
  if (!s.ParseFromString(state)) throw ConfigError("checkpoint: unreadable ME-ES state");
  std::vector<EsMember> members{member_};
  load_members(s, members);
  member_ = std::move(members.front());
  novelty_.load(s.novelty());
}

}  // namespace qdfleet
