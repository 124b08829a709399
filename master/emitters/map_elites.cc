#include "master/emitters/map_elites.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "common/config_error.h"
#include "common/rng.h"
#include "master/emitters/isoline.h"
#include "master/emitters/mutation.h"

namespace qdfleet {

EmitterFootprint MapElitesEmitter::footprint(const Config& me, const TaskSpec& /*spec*/) {
  return {std::max<uint64_t>(me.batch_size(), me.initial_population()), 0};
}

void MapElitesEmitter::validate(const Config& me, const std::string& where) {
  require(me.batch_size() >= 1 && me.batch_size() <= 10000000,
          "config: " + where + ".batch_size must be in [1, 1e7]");
  require(me.initial_population() <= 10000000,
          "config: " + where + ".initial_population must be <= 1e7");
  require(me.isoline().iso_sigma() >= 0 && std::isfinite(me.isoline().iso_sigma()),
          "config: " + where + ".isoline.iso_sigma must be finite and >= 0");
  require(me.isoline().line_sigma() >= 0 && std::isfinite(me.isoline().line_sigma()),
          "config: " + where + ".isoline.line_sigma must be finite and >= 0");
  require(me.gaussian().sigma() > 0 && std::isfinite(me.gaussian().sigma()),
          "config: " + where + ".gaussian.sigma must be finite and > 0");
  auto check_polynomial = [&](const config::PolynomialMutation& p, const std::string& at) {
    require(p.eta() > 0 && std::isfinite(p.eta()), "config: " + at + ".eta must be finite and > 0");
    require(p.rate() >= 0 && p.rate() <= 1, "config: " + at + ".rate must be in [0, 1]");
    require(!p.has_range() || p.range().min() < p.range().max(),
            "config: " + at + ".range: min must be below max");
  };
  check_polynomial(me.polynomial(), where + ".polynomial");
  check_polynomial(me.sbx().mutation(), where + ".sbx.mutation");
  require(me.sbx().eta() > 0 && std::isfinite(me.sbx().eta()), "config: " + where + ".sbx.eta must be finite and > 0");
  require(me.sbx().rate() >= 0 && me.sbx().rate() <= 1, "config: " + where + ".sbx.rate must be in [0, 1]");
  require(!me.sbx().has_range() || me.sbx().range().min() < me.sbx().range().max(),
          "config: " + where + ".sbx.range: min must be below max");
  require(!me.sbx().mutation().has_range(),
          "config: " + where + ".sbx.mutation.range: the crossover and its mutation share sbx.range");
}

namespace {

// The interval polynomial mutation and SBX work on: the configured one, else the task's
// bounds when they are finite and the same for every gene.
void gene_range(const config::GeneRange* range, const TaskSpec& spec, const std::string& where,
                double& min, double& max) {
  if (range != nullptr) {
    min = range->min();
    max = range->max();
    return;
  }
  const bool uniform = spec.genotype_lower.size() > 0 &&
                       (spec.genotype_lower.array() == spec.genotype_lower[0]).all() &&
                       (spec.genotype_upper.array() == spec.genotype_upper[0]).all();
  if (!uniform || !std::isfinite(spec.genotype_lower[0]) || !std::isfinite(spec.genotype_upper[0]))
    throw ConfigError("config: " + where + ".range: task '" + spec.name +
                      "' has no finite genotype bounds; give range { min: .. max: .. }");
  min = spec.genotype_lower[0];
  max = spec.genotype_upper[0];
}

}  // namespace

MapElitesEmitter::MapElitesEmitter(const config::MapElites& config, const TaskSpec& spec,
                                   uint64_t seed)
    : config_(config),
      batch_size_(static_cast<int>(config.batch_size())),
      initial_population_(config.initial_population() > 0
                              ? static_cast<int>(config.initial_population())
                              : static_cast<int>(config.batch_size())),
      lower_(spec.genotype_lower),
      upper_(spec.genotype_upper),
      spec_(spec),
      seed_(seed) {
  if (config.has_polynomial())
    gene_range(config.polynomial().has_range() ? &config.polynomial().range() : nullptr, spec,
               "emitter.map_elites.polynomial", range_min_, range_max_);
  if (config.has_sbx())
    gene_range(config.sbx().has_range() ? &config.sbx().range() : nullptr, spec,
               "emitter.map_elites.sbx", range_min_, range_max_);
}

CandidateBatch MapElitesEmitter::do_ask(uint64_t generation, const Archive& archive) {
  return children(generation, archive);
}

CandidateBatch MapElitesEmitter::children(uint64_t generation, const Archive& archive) {
  Rng rng(derive_key(seed_, static_cast<uint64_t>(Stream::kVariation), generation));
  if (archive.filled() == 0) {
    const int n = generation == 0 ? initial_population_ : batch_size_;
    return CandidateBatch::from_genotypes(initial_genotypes(spec_, n, rng));
  }
  const config::MapElites::VariationCase v = config_.variation_case();
  if (v == config::MapElites::kIsoline || v == config::MapElites::VARIATION_NOT_SET)
    return isoline_children(archive, rng);
  return CandidateBatch::from_genotypes(vary(archive, rng));
}

CandidateBatch MapElitesEmitter::isoline_children(const Archive& archive, Rng& rng) const {
  const int g = archive.genotype_dim();
  const std::vector<int> cells = archive.sample_cells(2 * batch_size_, rng);
  // The draws of isoline_variation: the children are its columns bit for bit.
  const IsolineNoise noise = take_isoline_noise(rng, g, batch_size_);
  CandidateBatch batch(g);
  batch.set_bounds(lower_, upper_);
  // The distinct cells, sorted, and each one's base once it has one (bases are numbered in
  // the order the children first name them).
  std::vector<int> distinct = cells;
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  std::vector<int> base_of_cell(distinct.size(), -1);
  batch.reserve_bases(static_cast<int>(distinct.size()));
  auto base = [&](int cell) {
    int& b = base_of_cell[std::lower_bound(distinct.begin(), distinct.end(), cell) - distinct.begin()];
    if (b >= 0) return b;
    b = batch.add_base(archive.genotypes().col(cell));
    batch.set_base_elite(b, archive.elite_id(cell), archive.elite_digest(cell));
    return b;
  };
  const float iso = static_cast<float>(config_.isoline().iso_sigma());
  const float line = static_cast<float>(config_.isoline().line_sigma());
  for (int j = 0; j < batch_size_; ++j) {
    const int x1 = base(cells[j]);
    const int x2 = base(cells[batch_size_ + j]);
    batch.add_isoline_child(x1, x2, iso, line, noise.key, noise.iso_element(j), noise.line_element(j));
  }
  return batch;
}

Eigen::MatrixXf MapElitesEmitter::vary(const Archive& archive, Rng& rng) const {
  const int g = archive.genotype_dim();
  auto parents = [&](const std::vector<int>& cells, int first, int n) {
    Eigen::MatrixXf p(g, n);
    for (int j = 0; j < n; ++j) p.col(j) = archive.genotypes().col(cells[first + j]);
    return p;
  };
  switch (config_.variation_case()) {
    case config::MapElites::kGaussian: {
      const std::vector<int> cells = archive.sample_cells(batch_size_, rng);
      return gaussian_mutation(parents(cells, 0, batch_size_),
                               static_cast<float>(config_.gaussian().sigma()), lower_, upper_, rng);
    }
    case config::MapElites::kPolynomial: {
      const std::vector<int> cells = archive.sample_cells(batch_size_, rng);
      Eigen::MatrixXf x = parents(cells, 0, batch_size_);
      const config::PolynomialMutation& p = config_.polynomial();
      polynomial_mutation(x, p.eta(), p.rate(), range_min_, range_max_, lower_, upper_, rng);
      return x;
    }
    case config::MapElites::kSbx: {
      const int pairs = (batch_size_ + 1) / 2;
      const std::vector<int> cells = archive.sample_cells(2 * pairs, rng);
      const config::SbxCrossover& s = config_.sbx();
      Eigen::MatrixXf x = sbx_crossover(parents(cells, 0, pairs), parents(cells, pairs, pairs), s.eta(),
                                        s.rate(), range_min_, range_max_, lower_, upper_, rng);
      polynomial_mutation(x, s.mutation().eta(), s.mutation().rate(), range_min_, range_max_,
                          lower_, upper_, rng);
      return x.leftCols(batch_size_);
    }
    case config::MapElites::kIsoline:
    case config::MapElites::VARIATION_NOT_SET:
      break;
  }
  throw std::logic_error("MapElitesEmitter::vary: Iso+LineDD children are isoline_children()'s");
}

InsertStats MapElitesEmitter::do_tell(uint64_t /*generation*/, const CandidateBatch& candidates,
                                      const Evaluations& evaluations, Archive& archive) {
  return archive.add(lazy_offers(candidates, evaluations));
}

}  // namespace qdfleet
