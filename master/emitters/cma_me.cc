#include "master/emitters/cma_me.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "common/config_error.h"
#include "common/rng.h"
#include "proto/emitters/cma_state.pb.h"

namespace qdfleet {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Streams under the seed: the emitters' samples (one CMA-ES key each) and the draws of their
// restarts, so neither depends on the other.
enum class CmaStream : uint64_t { kSamples = 1, kRestart = 2, kDirection = 3 };

int population_of(const config::CmaMe& c) { return static_cast<int>(c.batch_size()); }

int proposers_of(const config::CmaMe& c) {
  return c.emitters_per_generation() > 0 ? static_cast<int>(c.emitters_per_generation())
                                         : static_cast<int>(c.pool_size());
}

std::string gigabytes(double bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f GB", bytes / 1e9);
  return text;
}

}  // namespace

std::vector<int> rank_by_stage_then_value(const std::vector<int>& candidates, const std::vector<uint8_t>& valid,
                                          const std::vector<int>& stage, const std::vector<double>& value) {
  std::vector<int> order = candidates;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    if (valid[a] != valid[b]) return valid[a] > valid[b];
    if (!valid[a]) return a < b;
    if (stage[a] != stage[b]) return stage[a] > stage[b];
    if (value[a] != value[b]) return value[a] > value[b];
    return a < b;
  });
  return order;
}

double annealed_threshold(double threshold, int k, double mean_fitness, double alpha) {
  const double keep = std::pow(1 - alpha, k);
  return keep * threshold + (1 - keep) * mean_fitness;
}

void CmaMeEmitter::validate(const Config& c, const std::string& where) {
  require(c.pool_size() >= 1 && c.pool_size() <= 10000,
          "config: " + where + ".pool_size must be in [1, 10000] (an empty pool proposes nothing)");
  require(c.batch_size() == 0 || (c.batch_size() >= 2 && c.batch_size() <= 1000000),
          "config: " + where + ".batch_size must be 0 (CMA-ES's default) or in [2, 1e6]");
  require(c.sigma() > 0 && std::isfinite(c.sigma()), "config: " + where + ".sigma must be finite and > 0");
  require(c.emitters_per_generation() <= c.pool_size(),
          "config: " + where + ".emitters_per_generation must be at most pool_size (0: all of them)");
  require(c.archive_learning_rate() >= 0 && c.archive_learning_rate() <= 1,
          "config: " + where + ".archive_learning_rate must be in [0, 1] (1: CMA-ME)");
  require(!c.has_min_threshold() || std::isfinite(c.min_threshold()),
          "config: " + where + ".min_threshold must be finite (leave it unset for -infinity)");
  require(c.archive_learning_rate() == 1 || c.has_min_threshold(),
          "config: " + where + ".min_threshold must be set when archive_learning_rate is below 1 (CMA-MAE "
          "anneals the thresholds up from it; e.g. the lowest fitness the task gives)");
}

EmitterFootprint CmaMeEmitter::footprint(const Config& c, const TaskSpec& spec) {
  const int n = spec.genotype_dim;
  const uint64_t lambda = c.batch_size() > 0 ? c.batch_size() : 4 + static_cast<uint64_t>(3 * std::log(n));
  const double pool = c.pool_size();
  // Each emitter's distribution plus its population's draws and samples.
  const double per_emitter = CmaEs::state_bytes(n, c.separable()) + 16.0 * n * static_cast<double>(lambda);
  EmitterFootprint f;
  f.candidates = lambda * static_cast<uint64_t>(proposers_of(c));
  f.state_bytes = static_cast<uint64_t>(std::min(pool * per_emitter, 1.8e19));
  f.saved_state_bytes = static_cast<uint64_t>(std::min(pool * CmaEs::state_bytes(n, c.separable()), 1.8e19));
  if (!c.separable())
    f.memory_advice = "a full covariance of " + std::to_string(n) + " genes takes " +
                      gigabytes(CmaEs::state_bytes(n, false)) + " per emitter, " +
                      gigabytes(pool * CmaEs::state_bytes(n, false)) + " for the pool of " +
                      std::to_string(c.pool_size()) + "; set emitter.cma_me.separable: true (a diagonal "
                      "covariance, " + gigabytes(pool * CmaEs::state_bytes(n, true)) + " for the pool)";
  return f;
}

CmaMeEmitter::CmaMeEmitter(const Config& config, const TaskSpec& spec, uint64_t seed)
    : config_(config),
      lower_(spec.genotype_lower),
      upper_(spec.genotype_upper),
      centre_(0.5 * (spec.init_lower.cast<double>() + spec.init_upper.cast<double>())),
      descriptor_range_(spec.descriptor_upper - spec.descriptor_lower),
      seed_(seed),
      min_threshold_(config.has_min_threshold() ? config.min_threshold() : -kInf) {
  CmaParameters p;
  p.population = population_of(config);
  p.sigma = config.sigma();
  p.separable = config.separable();
  members_.reserve(config.pool_size());
  directions_.resize(descriptor_range_.size(), config.pool_size());
  for (uint32_t m = 0; m < config.pool_size(); ++m) {
    members_.emplace_back(centre_, p, derive_key(seed, static_cast<uint64_t>(CmaStream::kSamples), m));
    directions_.col(m) = draw_direction(derive_key(seed, static_cast<uint64_t>(CmaStream::kDirection), m));
  }
  evaluations_.assign(config.pool_size(), 0);
}

Eigen::VectorXd CmaMeEmitter::draw_direction(uint64_t key) const {
  Eigen::VectorXf z(descriptor_range_.size());
  Rng(key).normals(z.data(), static_cast<size_t>(z.size()));
  return z.cast<double>().cwiseProduct(descriptor_range_);
}

bool CmaMeEmitter::restarts_without_improvement() const {
  switch (config_.restart_rule()) {
    case config::CmaMe::NO_IMPROVEMENT: return true;
    case config::CmaMe::BASIC: return false;
    case config::CmaMe::DEFAULT: break;
  }
  return config_.ranking() != config::CmaMe::OPTIMIZING && !annealing();
}

std::vector<int> CmaMeEmitter::proposers() const {
  std::vector<int> order(members_.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return evaluations_[a] < evaluations_[b]; });
  order.resize(static_cast<size_t>(proposers_of(config_)));
  std::sort(order.begin(), order.end());
  return order;
}

CandidateBatch CmaMeEmitter::do_ask(uint64_t /*generation*/, const Archive& /*archive*/) {
  const std::vector<int> who = proposers();
  int total = 0;
  for (int m : who) total += members_[m].population();
  Eigen::MatrixXf x(centre_.size(), total);
  int column = 0;
  for (int m : who) {
    const Eigen::MatrixXd& samples = members_[m].ask();
    x.middleCols(column, samples.cols()) = samples.cast<float>();
    column += static_cast<int>(samples.cols());
  }
  x = x.array().max(lower_.replicate(1, total).array()).min(upper_.replicate(1, total).array()).matrix();
  return CandidateBatch::from_genotypes(x);
}

InsertStats CmaMeEmitter::do_tell(uint64_t generation, const CandidateBatch& candidates,
                                  const Evaluations& evaluations, Archive& archive) {
  const int n = evaluations.size();
  if (annealing() && thresholds_.empty()) thresholds_.assign(static_cast<size_t>(archive.cells()), min_threshold_);
  if (annealing() && thresholds_.size() != static_cast<size_t>(archive.cells()))
    throw ConfigError("checkpoint: the CMA-MAE thresholds are of an archive of " + std::to_string(thresholds_.size()) +
                      " cells, not " + std::to_string(archive.cells()));
  // What each candidate did, against the archive before this generation's insertion.
  std::vector<uint8_t> valid(n, 0), entered(n, 0);
  std::vector<int> cell(n, -1), improvement_stage(n, 0);
  std::vector<double> improvement(n, 0);
  for (int i = 0; i < n; ++i) {
    const double f = evaluations.fitness[i];
    const auto d = evaluations.descriptors.col(i);
    valid[i] = evaluations.valid[i] && std::isfinite(f) && d.allFinite();
    if (!valid[i]) continue;
    cell[i] = archive.locator().locate(d.data());
    if (annealing()) {
      improvement[i] = f - thresholds_[cell[i]];
      entered[i] = f > thresholds_[cell[i]];
    } else if (!archive.is_filled(cell[i])) {
      entered[i] = f > min_threshold_;
      improvement_stage[i] = entered[i] ? 2 : 0;
      improvement[i] = entered[i] ? f : f - min_threshold_;
    } else {
      const double elite = archive.fitness()[cell[i]];
      entered[i] = f > elite;
      improvement_stage[i] = entered[i] ? 1 : 0;
      improvement[i] = f - elite;
    }
  }

  // Each proposer's update, from its own candidates' ranking (each writes only its own
  // candidates' stages and values).
  std::vector<int> told;
  std::vector<uint8_t> any_entered, flat;
  std::vector<int> stage(n, 0);
  std::vector<double> value(n, 0);
  int first = 0;
  for (int m : proposers()) {
    CmaEs& cma = members_[m];
    const int lambda = cma.population();
    if (first + lambda > n) break;  // the budget cut this emitter's population: no update
    std::vector<int> own(lambda);
    std::iota(own.begin(), own.end(), first);
    for (int i : own) {
      if (!valid[i]) continue;
      switch (config_.ranking()) {
        case config::CmaMe::IMPROVEMENT:
          stage[i] = improvement_stage[i];
          value[i] = improvement[i];
          break;
        case config::CmaMe::RANDOM_DIRECTION:
          stage[i] = entered[i];
          value[i] = evaluations.descriptors.col(i).dot(directions_.col(m));
          break;
        case config::CmaMe::OPTIMIZING:
          value[i] = evaluations.fitness[i];
          break;
      }
    }
    const std::vector<int> ranking = rank_by_stage_then_value(own, valid, stage, value);
    std::vector<int> local(ranking.size());
    for (size_t r = 0; r < ranking.size(); ++r) local[r] = ranking[r] - first;
    cma.tell(local);
    evaluations_[m] += static_cast<uint64_t>(lambda);
    told.push_back(m);
    any_entered.push_back(std::any_of(own.begin(), own.end(), [&](int i) { return entered[i] != 0; }));
    const int best = ranking.front(), worst = ranking.back();
    flat.push_back(!valid[best] || (valid[worst] && stage[best] == stage[worst] && value[best] - value[worst] < 1e-12));
    first += lambda;
  }

  const InsertStats stats = archive.add(offers(candidates, evaluations));

  if (annealing()) {
    std::vector<int> passed(thresholds_.size(), 0);
    std::vector<double> sum(thresholds_.size(), 0);
    for (int i = 0; i < n; ++i)
      if (entered[i]) {
        ++passed[cell[i]];
        sum[cell[i]] += evaluations.fitness[i];
      }
    for (int i = 0; i < n; ++i) {
      const int c = cell[i];
      if (!entered[i] || passed[c] == 0) continue;
      thresholds_[c] = annealed_threshold(thresholds_[c], passed[c], sum[c] / passed[c], config_.archive_learning_rate());
      passed[c] = 0;  // once per cell
    }
  }

  for (size_t k = 0; k < told.size(); ++k) {
    const int m = told[k];
    const bool stalled = restarts_without_improvement() && !any_entered[k];
    if (stalled || flat[k] || members_[m].stop() != CmaStop::kNone) restart(m, generation, archive);
  }
  return stats;
}

void CmaMeEmitter::restart(int m, uint64_t generation, const Archive& archive) {
  Rng rng(derive_key(seed_, static_cast<uint64_t>(CmaStream::kRestart), generation, static_cast<uint64_t>(m)));
  Eigen::VectorXd mean = centre_;
  if (archive.filled() > 0) mean = archive.genotypes().col(archive.sample_cells(1, rng).front()).cast<double>();
  members_[m].restart(mean, config_.sigma());
  evaluations_[m] = 0;
  if (config_.ranking() == config::CmaMe::RANDOM_DIRECTION)
    directions_.col(m) = draw_direction(derive_key(rng.next_u64(), static_cast<uint64_t>(CmaStream::kDirection)));
  ++restarts_;
}

std::string CmaMeEmitter::save_state() const {
  checkpoint::CmaMeState s;
  for (const CmaEs& cma : members_) s.add_members(cma.save());
  s.mutable_evaluations()->Add(evaluations_.begin(), evaluations_.end());
  s.mutable_directions()->Add(directions_.data(), directions_.data() + directions_.size());
  s.mutable_thresholds()->Add(thresholds_.begin(), thresholds_.end());
  s.set_restarts(restarts_);
  return s.SerializeAsString();
}

void CmaMeEmitter::load_state(const std::string& state) {
  checkpoint::CmaMeState s;
  if (!s.ParseFromString(state)) throw ConfigError("checkpoint: unreadable CMA-ME state");
  if (s.members_size() != pool_size() || s.evaluations_size() != pool_size() ||
      s.directions_size() != directions_.size())
    throw ConfigError("checkpoint: the CMA-ME state is of another pool (" + std::to_string(s.members_size()) +
                      " emitters; the config has " + std::to_string(pool_size()) + ")");
  for (int m = 0; m < pool_size(); ++m) members_[m].load(s.members(m));
  evaluations_.assign(s.evaluations().begin(), s.evaluations().end());
  std::copy(s.directions().begin(), s.directions().end(), directions_.data());
  thresholds_.assign(s.thresholds().begin(), s.thresholds().end());
  restarts_ = s.restarts();
}

}  // namespace qdfleet
