#include "master/emitters/es_member.h"

#include <algorithm>
#include <cmath>

#include "common/config_error.h"
#include "common/rng.h"

namespace qdfleet {

EsParameters es_parameters(const config::EsParameters& c, int default_population, float default_l2) {
  EsParameters p;
  p.population = c.has_population() ? static_cast<int>(c.population()) : default_population;
  p.sigma = static_cast<float>(c.sigma());
  p.learning_rate = static_cast<float>(c.learning_rate());
  p.l2_coefficient = c.has_l2_coefficient() ? static_cast<float>(c.l2_coefficient()) : default_l2;
  return p;
}

void restart_member(EsMember& member, const Eigen::Ref<const Eigen::VectorXf>& genotype) {
  member.es.restart(genotype);
  member.evaluated = false;
  member.restarted = true;
}

void validate_es_parameters(const config::EsParameters& es, const std::string& where) {
  if (es.has_population())
    require(es.population() >= 2 && es.population() % 2 == 0 && es.population() <= 1000000,
            "config: " + where + ".population must be even and in [2, 1e6] (mirrored pairs)");
  require(es.sigma() > 0 && std::isfinite(es.sigma()), "config: " + where + ".sigma must be > 0");
  require(es.learning_rate() > 0 && std::isfinite(es.learning_rate()),
          "config: " + where + ".learning_rate must be > 0");
  require(es.l2_coefficient() >= 0 && std::isfinite(es.l2_coefficient()),
          "config: " + where + ".l2_coefficient must be >= 0");
}

void validate_novelty(const config::NoveltyConfig& n, const std::string& where) {
  require(n.k() >= 1 && n.k() <= 10000, "config: " + where + ".k must be in [1, 10000]");
  require(n.fifo_size() >= 1 && n.fifo_size() <= 10000000,
          "config: " + where + ".fifo_size must be in [1, 1e7]");
}

Eigen::VectorXf random_genotype(const TaskSpec& spec, uint64_t key) {
  Rng rng(key);
  Eigen::VectorXf x(spec.genotype_dim);
  for (int k = 0; k < spec.genotype_dim; ++k)
    x[k] = spec.init_lower[k] + (spec.init_upper[k] - spec.init_lower[k]) * static_cast<float>(rng.uniform());
  return x;
}

std::vector<EsMember> make_members(int count, const EsParameters& parameters,
                                   const TaskSpec& spec, uint64_t seed) {
  std::vector<EsMember> members;
  members.reserve(count);
  for (int m = 0; m < count; ++m) {
    const uint64_t key = derive_key(seed, static_cast<uint64_t>(Stream::kEs), static_cast<uint64_t>(m));
    members.push_back(
        EsMember{EsOptimizer(random_genotype(spec, derive_key(key, 0)), parameters, derive_key(key, 1)),
                 false, 0, false, false, 0.0, Eigen::VectorXd(), false});
  }
  return members;
}

int append_es_step(CandidateBatch& batch, const EsOptimizer& es, uint64_t step, bool with_mean) {
  const int first = batch.size();
  const int base = batch.add_base(es.mean());
  if (with_mean) batch.add_candidate(base);
  for (int i = 0; i < es.population(); ++i)
    batch.add_candidate(base, es.sample_scale(i), es.noise_key(step, i / 2));
  return first;
}

Eigen::VectorXf ranks_valid_first(const Eigen::VectorXd& objective, const std::vector<uint8_t>& valid) {
  const int n = static_cast<int>(objective.size());
  double lowest = 0;
  bool any = false;
  for (int i = 0; i < n; ++i)
    if (valid[i] && std::isfinite(objective[i])) {
      lowest = any ? std::min(lowest, objective[i]) : objective[i];
      any = true;
    }
  Eigen::VectorXf s(n);
  for (int i = 0; i < n; ++i)
    s[i] = static_cast<float>(valid[i] && std::isfinite(objective[i]) ? objective[i] : lowest - 1);
  return centered_ranks(s);
}

bool es_step(EsMember& member, uint64_t step, const Eigen::VectorXd& objective,
             const std::vector<uint8_t>& valid, const TaskSpec& spec) {
  int n_valid = 0;
  for (size_t i = 0; i < valid.size(); ++i) n_valid += valid[i] && std::isfinite(objective[i]);
  if (n_valid < 2) return false;
  member.es.update(step, ranks_valid_first(objective, valid));
  member.restarted = false;
  member.es.set_mean(member.es.mean().cwiseMax(spec.genotype_lower).cwiseMin(spec.genotype_upper));
  member.evaluated = false;
  return true;
}

uint64_t es_member_bytes(const TaskSpec& spec) {
  return 4 * sizeof(float) * static_cast<uint64_t>(spec.genotype_dim);  // mean, m, v, gradient
}

uint64_t novelty_bytes(const config::NoveltyConfig& c, const TaskSpec& spec) {
  const uint64_t points = c.source() == config::NoveltyConfig::FIFO ? c.fifo_size() : 1024;
  return points * sizeof(double) * static_cast<uint64_t>(spec.descriptor_dim);
}

EmitterFootprint es_footprint(uint64_t members, int population, const config::NoveltyConfig& novelty,
                              const TaskSpec& spec) {
  return {members * (static_cast<uint64_t>(population) + 1),
          members * es_member_bytes(spec) + novelty_bytes(novelty, spec)};
}

NoveltyScorer::NoveltyScorer(const config::NoveltyConfig& c, int descriptor_dim)
    : source_(c.source()),
      k_(static_cast<int>(c.k())),
      novelty_(c.source() == config::NoveltyConfig::FIFO ? static_cast<int>(c.fifo_size()) : 1024,
               descriptor_dim, c.source() == config::NoveltyConfig::ALL) {}

void NoveltyScorer::add(const Eigen::MatrixXd& descriptors, const std::vector<uint8_t>& valid) {
  if (source_ == config::NoveltyConfig::ELITES) return;
  for (int j = 0; j < descriptors.cols(); ++j)
    if (valid[j] && descriptors.col(j).allFinite()) novelty_.add(descriptors.col(j).data());
}

Eigen::VectorXd NoveltyScorer::score(const Eigen::MatrixXd& descriptors, const Archive& archive) {
  if (source_ != config::NoveltyConfig::ELITES) return novelty_.novelty(descriptors, k_);
  const std::vector<int>& cells = archive.selection_order();
  if (cells.empty()) return Eigen::VectorXd::Zero(descriptors.cols());
  NoveltyArchive elites(static_cast<int>(cells.size()), archive.descriptor_dim());
  for (int c : cells) elites.add(archive.descriptors().col(c).data());
  return elites.novelty(descriptors, k_);
}

void save_members(const std::vector<EsMember>& members, checkpoint::EsEmitterState* state) {
  for (const EsMember& m : members) {
    checkpoint::EsMemberState* s = state->add_members();
    s->mutable_es()->ParseFromString(m.es.save());
    s->set_explore(m.explore);
    s->set_stale(static_cast<uint32_t>(m.stale));
    s->set_evaluated(m.evaluated);
    s->set_valid(m.valid);
    s->set_fitness(m.fitness);
    s->mutable_behaviour()->Add(m.descriptor.data(), m.descriptor.data() + m.descriptor.size());
    s->set_restarted(m.restarted);
  }
}

void load_members(const checkpoint::EsEmitterState& state, std::vector<EsMember>& members) {
  if (state.members_size() != static_cast<int>(members.size()))
    throw ConfigError("checkpoint: the emitter state has " + std::to_string(state.members_size()) +
                      " ES members, the config " + std::to_string(members.size()));
  for (size_t i = 0; i < members.size(); ++i) {
    const checkpoint::EsMemberState& s = state.members(static_cast<int>(i));
    EsMember& m = members[i];
    m.es.load(s.es().SerializeAsString());
    m.explore = s.explore();
    m.stale = static_cast<int>(s.stale());
    m.evaluated = s.evaluated();
    m.valid = s.valid();
    m.fitness = s.fitness();
    m.descriptor = Eigen::Map<const Eigen::VectorXd>(s.behaviour().data(), s.behaviour_size());
    m.restarted = s.restarted();
  }
}

}  // namespace qdfleet
