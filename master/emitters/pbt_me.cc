#include "master/emitters/pbt_me.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include "common/config_error.h"
#include "common/rng.h"
#include "common/exploration.h"
#include "master/emitters/policy_gradient.h"
#include "common/learning/training_work.h"

namespace qdfleet {

namespace {

// Sub-streams of the emitter's seed (under Stream::kLearner).
enum : uint64_t { kAgentInit = 11, kHyperparameters = 12, kTraining = 13, kSelection = 14, kOffspring = 15 };

// Training steps between the calling thread's keepalives.
constexpr int kStepsBetweenKeepalives = 100;

uint64_t key_of(uint64_t seed, uint64_t purpose, uint64_t a = 0, uint64_t b = 0) {
  return derive_key(seed, static_cast<uint64_t>(Stream::kLearner), purpose, a, b);
}

std::vector<int> critic_hidden(const config::PbtAgents& a) {
  if (a.critic_hidden_size() == 0) return {256, 256};
  return std::vector<int>(a.critic_hidden().begin(), a.critic_hidden().end());
}

}  // namespace

HyperparameterRanges PopulationEmitter::validate_agents(const config::PbtAgents& a, const std::string& where) {
  const std::string w = "config: " + where + ".agents.";
  require(a.population() >= 1 && a.population() <= 100000, w + "population must be in [1, 1e5]");
  require(a.training_steps() <= 100000000, w + "training_steps must be <= 1e8");
  require(a.exploration_episodes() >= 1 && a.exploration_episodes() <= 100000,
          w + "exploration_episodes must be in [1, 1e5] (an agent learns only from its exploring episodes)");
  require(a.replay_buffer_size() >= 1 && a.replay_buffer_size() <= 100000000, w + "replay_buffer_size must be in [1, 1e8]");
  require(a.transitions_batch_size() >= 1 && a.transitions_batch_size() <= 1000000,
          w + "transitions_batch_size must be in [1, 1e6]");
  require(a.soft_tau_update() > 0 && a.soft_tau_update() <= 1, w + "soft_tau_update must be in (0, 1]");
  require(a.critic_hidden_size() <= 8, w + "critic_hidden: at most 8 layers");
  for (uint32_t h : a.critic_hidden()) require(h >= 1 && h <= 4096, w + "critic_hidden entries must be in [1, 4096]");
  require(a.threads() <= 1024, w + "threads must be <= 1024");
  const AgentKind kind = a.kind() == config::PbtAgents::TD3 ? AgentKind::kTd3 : AgentKind::kSac;
  HyperparameterRanges r = HyperparameterRanges::paper(kind);
  // Each range: both ends or none, low <= high, and inside what the hyperparameter allows.
  auto take = [&](const char* name, bool set, const config::HyperparameterRange& range, HyperparameterRanges::Range& out,
                  double min, double max, bool open_min) {
    if (!set) return;
    const std::string f = w + name;
    require(range.has_low() && range.has_high(), f + " needs both low and high");
    require(std::isfinite(range.low()) && std::isfinite(range.high()) && range.low() <= range.high(),
            f + " is empty or not finite: low must be <= high");
    require((open_min ? range.low() > min : range.low() >= min) && range.high() <= max,
            f + " must lie in " + (open_min ? "(" : "[") + std::to_string(min) + ", " + std::to_string(max) + "]");
    out = {range.low(), range.high()};
  };
  const double inf = std::numeric_limits<double>::infinity();
  take("discount", a.has_discount(), a.discount(), r.discount, 0, 1, false);
  take("policy_learning_rate", a.has_policy_learning_rate(), a.policy_learning_rate(), r.policy_learning_rate, 0, 1, true);
  take("critic_learning_rate", a.has_critic_learning_rate(), a.critic_learning_rate(), r.critic_learning_rate, 0, 1, true);
  take("alpha_learning_rate", a.has_alpha_learning_rate(), a.alpha_learning_rate(), r.alpha_learning_rate, 0, 1, true);
  take("reward_scaling", a.has_reward_scaling(), a.reward_scaling(), r.reward_scaling, 0, inf, true);
  take("policy_noise", a.has_policy_noise(), a.policy_noise(), r.policy_noise, 0, 10, false);
  take("noise_clip", a.has_noise_clip(), a.noise_clip(), r.noise_clip, 0, 10, false);
  take("exploration_noise", a.has_exploration_noise(), a.exploration_noise(), r.exploration_noise, 0,
       kMaxExplorationScale, false);
  return r;
}

AgentShape PopulationEmitter::agent_shape(const config::PbtAgents& a, const TaskSpec& spec) {
  AgentShape s;
  s.kind = a.kind() == config::PbtAgents::TD3 ? AgentKind::kTd3 : AgentKind::kSac;
  s.obs_dim = spec.mdp.obs_dim;
  s.action_dim = spec.mdp.action_dim;
  s.state_dim = 0;  // the agents learn from rewards only
  s.policy_hidden = spec.mdp.policy_hidden;
  s.critic_hidden = critic_hidden(a);
  s.batch_size = static_cast<int>(a.transitions_batch_size());
  s.tau = a.soft_tau_update();
  s.buffer_capacity = static_cast<int64_t>(a.replay_buffer_size());
  return s;
}

namespace {

void require_agent_task(const config::PbtAgents& a, const TaskSpec& spec, const std::string& where) {
  if (!spec.is_mdp())
    throw ConfigError("config: " + where + " trains RL agents and needs a task that is a Markov decision process (a "
                      "closed-loop policy with a reward every step); task '" + spec.name + "' is not");
  const bool sac = a.kind() != config::PbtAgents::TD3;
  if (sac != spec.mdp.tanh_gaussian)
    throw ConfigError("config: " + where + ".agents.kind " + (sac ? "SAC" : "TD3") + " needs task.robot.policy_head " +
                      (sac ? "TANH_GAUSSIAN (SAC's policy)" : "DETERMINISTIC"));
}

}  // namespace

uint64_t PopulationEmitter::full_buffers_bytes(const config::PbtAgents& a, const TaskSpec& spec) {
  const AgentShape s = agent_shape(a, spec);
  return static_cast<uint64_t>(a.population()) *
         ReplayBuffer::bytes_when_full(s.buffer_capacity, s.obs_dim, s.action_dim, s.state_dim);
}

EmitterFootprint PopulationEmitter::population_footprint(const PopulationSettings& s, const TaskSpec& spec) {
  const AgentShape shape = agent_shape(s.agents, spec);
  const uint64_t p = s.agents.population();
  const uint64_t explore = p * s.agents.exploration_episodes();
  EmitterFootprint f;
  f.candidates = std::max<uint64_t>(explore, p + static_cast<uint64_t>(s.offspring));
  // Every agent with a full buffer; one generation's trajectories wait in the batch; the
  // children's genes.
  const uint64_t agents = p * Agent::state_bytes(shape);
  const uint64_t trajectories = f.candidates * (spec.mdp.episode_length + 1) * spec.mdp.shape().row_width() * 4;
  const uint64_t genes = 4 * static_cast<uint64_t>(Agent::learnables_size(shape)) + 8 * AgentHyperparameters::kCount;
  f.state_bytes = agents + trajectories + static_cast<uint64_t>(s.offspring) * genes;
  // The buffers are the checkpoint's attachments (save_attachments).
  f.saved_attachment_bytes = full_buffers_bytes(s.agents, spec);
  f.saved_state_bytes = agents - f.saved_attachment_bytes;
  if (s.offspring > 0 || s.counts.from_archive > 0) f.bytes_per_elite = f.saved_bytes_per_elite = genes;
  return f;
}

PopulationEmitter::PopulationEmitter(PopulationSettings settings, const TaskSpec& spec, uint64_t seed,
                                     const std::string& where)
    : settings_(std::move(settings)),
      spec_((require_agent_task(settings_.agents, spec, where), spec)),
      shape_(agent_shape(settings_.agents, spec)),
      seed_(seed),
      threads_(learner_threads(settings_.agents.threads())) {
  // "The parameters of all agents in the population are identically initialized" (PBT-ME
  // Sec. 4); their hyperparameters differ.
  const int p = static_cast<int>(settings_.agents.population());
  agents_.reserve(p);
  for (int i = 0; i < p; ++i) agents_.emplace_back(shape_, draw_hyperparameters(0, i), key_of(seed_, kAgentInit));
  reset_buffer_origins();
}

void PopulationEmitter::reset_buffer_origins() {
  buffer_origins_.resize(agents_.size());
  for (size_t i = 0; i < buffer_origins_.size(); ++i) buffer_origins_[i] = static_cast<int>(i);
}

AgentHyperparameters PopulationEmitter::draw_hyperparameters(uint64_t generation, int agent) const {
  Rng rng(key_of(seed_, kHyperparameters, generation, static_cast<uint64_t>(agent)));
  return settings_.ranges.draw(rng);
}

const AgentGenes* PopulationEmitter::elite_genes(int cell) const {
  const auto it = elites_.find(cell);
  return it == elites_.end() ? nullptr : &it->second;
}

int PopulationEmitter::counted_evaluations(const CandidateBatch& candidates) const {
  return settings_.passive_archive && asked_ == Phase::kEvaluate ? 0 : candidates.size();
}

uint64_t PopulationEmitter::counted_environment_steps(const CandidateBatch& candidates,
                                                      const Evaluations& evaluations) const {
  if (settings_.passive_archive && asked_ == Phase::kEvaluate) return 0;
  return Emitter::counted_environment_steps(candidates, evaluations);
}

CandidateBatch PopulationEmitter::do_ask(uint64_t generation, const Archive& archive) {
  if (buffers_pending_) throw std::logic_error("PBT: resumed without the checkpoint's attachments (its buffers)");
  CandidateBatch batch(spec_.genotype_dim);
  pending_.clear();
  asked_ = phase_;
  if (phase_ == Phase::kExplore) {
    const int episodes = static_cast<int>(settings_.agents.exploration_episodes());
    for (const Agent& a : agents_) {
      const int base = batch.add_base(a.policy());
      for (int e = 0; e < episodes; ++e) {
        batch.add_candidate(base);
        batch.set_exploration(batch.size() - 1, a.exploration());
      }
    }
    return batch;
  }
  for (const Agent& a : agents_) batch.add_genotype(a.policy());
  // Only exploring episodes (and the first evaluations) fill the buffers.
  batch.set_trajectories_wanted(phase_ == Phase::kInit);
  if (phase_ == Phase::kInit) {
    // Alg. 1: P + M random agents; the M beyond the population only enter the archive.
    for (int j = 0; j < settings_.offspring; ++j) {
      const Agent random(shape_, draw_hyperparameters(0, population() + j),
                         key_of(seed_, kAgentInit, 1 + static_cast<uint64_t>(j)));
      batch.add_genotype(random.policy());
      pending_.push_back(random.genes());
    }
  } else if (archive.filled() > 0) {
    add_offspring(generation, archive, batch);
  }
  return batch;
}

void PopulationEmitter::add_offspring(uint64_t generation, const Archive& archive, CandidateBatch& batch) {
  const int m = settings_.offspring;
  if (m == 0) return;
  Rng rng(key_of(seed_, kOffspring, generation));
  const std::vector<int> cells = archive.sample_cells(2 * m, rng);
  const float iso = static_cast<float>(settings_.iso_sigma), line = static_cast<float>(settings_.line_sigma);
  for (int j = 0; j < m; ++j) {
    const AgentGenes* a = elite_genes(cells[j]);
    const AgentGenes* b = elite_genes(cells[m + j]);
    if (a == nullptr || b == nullptr) throw std::logic_error("PBT-ME: an archive elite without agent genes");
    const Eigen::VectorXf p1 = archive.genotypes().col(cells[j]), p2 = archive.genotypes().col(cells[m + j]);
    // x = x1 + iso * N(0, I) + line * xi * (x2 - x1), one xi for the whole agent (QDax).
    float xi;
    rng.normals(&xi, 1);
    Eigen::VectorXf noise(p1.size());
    rng.normals(noise.data(), static_cast<size_t>(noise.size()));
    const Eigen::VectorXf policy =
        (p1 + iso * noise + line * xi * (p2 - p1)).cwiseMax(spec_.genotype_lower).cwiseMin(spec_.genotype_upper);
    Eigen::VectorXf learnt_noise(a->learnables.size());
    rng.normals(learnt_noise.data(), static_cast<size_t>(learnt_noise.size()));
    AgentGenes child;
    child.learnables = a->learnables + iso * learnt_noise + line * xi * (b->learnables - a->learnables);
    child.hyperparameters = a->hyperparameters;
    batch.add_genotype(policy);
    pending_.push_back(std::move(child));
  }
}

InsertStats PopulationEmitter::offer(const CandidateBatch& candidates, const Evaluations& evaluations, Archive& archive) {
  const EvaluatedBatch batch = offers(candidates.slice(0, evaluations.size()), evaluations);
  std::vector<uint8_t> entered;
  const InsertStats stats = archive.add(batch, &entered);
  if (!keeps_elites()) return stats;
  for (int i = 0; i < batch.size(); ++i) {
    if (!entered[i]) continue;
    const int cell = archive.locator().locate(batch.descriptors.col(i).data());
    elites_[cell] = i < population() ? agents_[i].genes() : pending_.at(static_cast<size_t>(i - population()));
  }
  return stats;
}

InsertStats PopulationEmitter::do_tell(uint64_t generation, const CandidateBatch& candidates,
                                       const Evaluations& evaluations, Archive& archive) {
  const int n = evaluations.size();
  auto recorded = [&](int i) {
    return evaluations.valid[i] && i < static_cast<int>(evaluations.trajectories.size()) &&
           evaluations.trajectories[i].steps() > 0;
  };
  if (asked_ == Phase::kExplore) {
    const int episodes = static_cast<int>(settings_.agents.exploration_episodes());
    {
      const TrainingTimer timer(*this);
      std::vector<int64_t> added_before;
      for (const Agent& a : agents_) added_before.push_back(a.buffer().added());
      for (int i = 0; i < n; ++i) {
        if (recorded(i)) agents_[static_cast<size_t>(i / episodes)].buffer().add(evaluations.trajectories[i]);
      }
      if (training_deferred()) {
        std::vector<TrainingWork::Job> jobs;
        for (int i = 0; i < population(); ++i)
          jobs.push_back({i, static_cast<int>(settings_.agents.training_steps()),
                          key_of(seed_, kTraining, generation, static_cast<uint64_t>(i))});
        leave_training(std::make_shared<TrainingWork>(agents_, shape_, std::move(jobs), buffer_origins_,
                                                      std::move(added_before)));
      } else {
        train_all(generation);
      }
      reset_buffer_origins();
    }
    phase_ = Phase::kEvaluate;
    return {};
  }
  const InsertStats stats = offer(candidates, evaluations, archive);
  last_fitness_.assign(population(), -HUGE_VAL);
  for (int i = 0; i < std::min(n, population()); ++i)
    if (evaluations.valid[i]) last_fitness_[i] = evaluations.fitness[i];
  if (asked_ == Phase::kInit) {  // the first evaluations fill the buffers
    for (int i = 0; i < std::min(n, population()); ++i)
      if (recorded(i)) agents_[i].buffer().add(evaluations.trajectories[i]);
  } else {
    ++iterations_;
  }
  update_population(generation, archive);
  pending_.clear();
  phase_ = Phase::kExplore;
  return stats;
}

void PopulationEmitter::update_population(uint64_t generation, const Archive& archive) {
  Rng rng(key_of(seed_, kSelection, generation));
  const PbtPlan plan = pbt_plan(last_fitness_, settings_.counts, rng);
  for (const auto& [replaced, source] : plan.copies) {
    agents_[replaced] = agents_[source];
    buffer_origins_[static_cast<size_t>(replaced)] = buffer_origins_[static_cast<size_t>(source)];
    agents_[replaced].set_hyperparameters(draw_hyperparameters(generation, replaced));
  }
  for (int a : plan.from_archive) {
    if (archive.filled() == 0) break;
    const int cell = archive.sample_cells(1, rng)[0];
    const AgentGenes* genes = elite_genes(cell);
    if (genes == nullptr) continue;
    AgentGenes adopted = *genes;
    adopted.hyperparameters = draw_hyperparameters(generation, a);
    agents_[a].adopt(archive.genotypes().col(cell), adopted);
  }
}

void PopulationEmitter::train_all(uint64_t generation) {
  const int steps = static_cast<int>(settings_.agents.training_steps());
  const int p = population();
  const int threads = std::max(1, std::min(threads_, p));
  // Thread t trains agents t, t + threads, ...; each agent's steps are its own keyed stream.
  auto work = [&](int first) {
    for (int i = first; i < p; i += threads) {
      const uint64_t key = key_of(seed_, kTraining, generation, static_cast<uint64_t>(i));
      for (int done = 0; done < steps; done += kStepsBetweenKeepalives) {
        if (first == 0) keepalive();  // the calling thread's
        agents_[i].train(done, std::min(kStepsBetweenKeepalives, steps - done), key);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (std::thread& t : pool) t.join();
}

std::string PopulationEmitter::save_state() const {
  config::PbtState state;
  state.set_phase(static_cast<int>(phase_));
  for (const Agent& a : agents_) {
    config::PbtAgentState* s = state.add_agents();
    s->set_learner(a.save_learner());
    for (double v : a.hyperparameters().values()) s->add_hyperparameters(v);
  }
  for (double f : last_fitness_) state.add_last_fitness(f);
  for (const auto& [cell, genes] : elites_) {
    config::PbtElite* e = state.add_elites();
    e->set_cell(cell);
    e->mutable_learnables()->Add(genes.learnables.data(), genes.learnables.data() + genes.learnables.size());
    for (double v : genes.hyperparameters.values()) e->add_hyperparameters(v);
  }
  state.set_iterations(iterations_);
  return state.SerializeAsString();
}

std::vector<std::string> PopulationEmitter::save_attachments() const {
  std::vector<std::string> buffers;
  buffers.reserve(agents_.size());
  for (const Agent& a : agents_) buffers.push_back(a.buffer().save());
  return buffers;
}

void PopulationEmitter::load_state(const std::string& bytes) {
  config::PbtState state;
  if (!state.ParseFromString(bytes) || state.agents_size() != population() || state.phase() < 0 || state.phase() > 2)
    throw ConfigError("PBT state: not a checkpoint of this population (another config?)");
  if (state.buffers_omitted())
    throw ConfigError("PBT state: this checkpoint, written by an earlier version, holds the agents without their "
                      "replay buffers (then too large for a checkpoint): it keeps the run's archive (qd-archive reads "
                      "it) but cannot resume the run");
  const int64_t learnables = Agent::learnables_size(shape_);
  try {
    std::vector<Agent> agents;
    for (const config::PbtAgentState& s : state.agents()) {
      agents.emplace_back(shape_, AgentHyperparameters::from_values({s.hyperparameters().begin(), s.hyperparameters().end()}),
                          0);
      agents.back().load_learner(s.learner());
      if (s.has_replay_buffer()) agents.back().buffer().load(s.replay_buffer());
    }
    std::map<int, AgentGenes> elites;
    for (const config::PbtElite& e : state.elites()) {
      if (e.learnables_size() != learnables) throw std::runtime_error("an elite's genes of another shape");
      AgentGenes g;
      g.learnables = Eigen::Map<const Eigen::VectorXf>(e.learnables().data(), learnables);
      g.hyperparameters = AgentHyperparameters::from_values({e.hyperparameters().begin(), e.hyperparameters().end()});
      elites[e.cell()] = std::move(g);
    }
    agents_ = std::move(agents);
    reset_buffer_origins();
    elites_ = std::move(elites);
    // Checkpoints of earlier versions hold the buffers in the state; the others, as attachments.
    buffers_pending_ = !state.agents().empty() && !state.agents(0).has_replay_buffer();
  } catch (const std::exception& e) {
    throw ConfigError(std::string("PBT state: ") + e.what() + " (another config?)");
  }
  last_fitness_.assign(state.last_fitness().begin(), state.last_fitness().end());
  phase_ = static_cast<Phase>(state.phase());
  iterations_ = state.iterations();
}

void PopulationEmitter::load_attachments(const std::vector<std::string_view>& attachments) {
  const size_t expected = buffers_pending_ ? agents_.size() : 0;
  if (attachments.size() != expected)
    throw ConfigError("PBT state: " + std::to_string(attachments.size()) + " attachments, expected " +
                      std::to_string(expected) + " (one replay buffer an agent): not a checkpoint of this population");
  try {
    for (size_t i = 0; i < attachments.size(); ++i) agents_[i].buffer().load(attachments[i]);
  } catch (const std::exception& e) {
    throw ConfigError(std::string("PBT state: ") + e.what() + " (another config?)");
  }
  buffers_pending_ = false;
}

// --- PBT-ME and PBT ---------------------------------------------------------------------

PopulationSettings PbtMeEmitter::settings(const Config& c, const std::string& where) {
  PopulationSettings s;
  s.agents = c.agents();
  s.ranges = validate_agents(c.agents(), where);
  require(c.offspring() <= 1000000, "config: " + where + ".offspring must be <= 1e6");
  require(std::isfinite(c.iso_sigma()) && c.iso_sigma() >= 0, "config: " + where + ".iso_sigma must be finite and >= 0");
  require(std::isfinite(c.line_sigma()) && c.line_sigma() >= 0, "config: " + where + ".line_sigma must be finite and >= 0");
  s.counts = pbt_counts(static_cast<int>(c.agents().population()), c.worst_fraction(), c.best_fraction(),
                        c.archive_fraction(), where);
  s.offspring = static_cast<int>(c.offspring());
  s.iso_sigma = c.iso_sigma();
  s.line_sigma = c.line_sigma();
  return s;
}

void PbtMeEmitter::validate(const Config& c, const std::string& where) { settings(c, where); }

EmitterFootprint PbtMeEmitter::footprint(const Config& c, const TaskSpec& spec) {
  require_agent_task(c.agents(), spec, "emitter.pbt_me");
  return population_footprint(settings(c, "emitter.pbt_me"), spec);
}

PbtMeEmitter::PbtMeEmitter(const Config& c, const TaskSpec& spec, uint64_t seed)
    : PopulationEmitter(settings(c, "emitter.pbt_me"), spec, seed, "emitter.pbt_me") {}

PopulationSettings PbtEmitter::settings(const Config& c, const std::string& where) {
  PopulationSettings s;
  s.agents = c.agents();
  s.ranges = validate_agents(c.agents(), where);
  s.counts = pbt_counts(static_cast<int>(c.agents().population()), c.worst_fraction(), c.best_fraction(), 0, where);
  s.passive_archive = true;
  return s;
}

void PbtEmitter::validate(const Config& c, const std::string& where) { settings(c, where); }

EmitterFootprint PbtEmitter::footprint(const Config& c, const TaskSpec& spec) {
  require_agent_task(c.agents(), spec, "emitter.pbt");
  return population_footprint(settings(c, "emitter.pbt"), spec);
}

PbtEmitter::PbtEmitter(const Config& c, const TaskSpec& spec, uint64_t seed)
    : PopulationEmitter(settings(c, "emitter.pbt"), spec, seed, "emitter.pbt") {}

}  // namespace qdfleet
