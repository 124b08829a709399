#include "master/emitters/map_elites.h"

#include <cmath>

#include "common/config_error.h"
#include "common/rng.h"
#include "master/emitters/isoline.h"

namespace qdfleet {

void MapElitesEmitter::validate(const Config& me, const std::string& where) {
  require(me.batch_size() >= 1 && me.batch_size() <= 10000000,
          "config: " + where + ".batch_size must be in [1, 1e7]");
  require(me.initial_population() <= 10000000,
          "config: " + where + ".initial_population must be <= 1e7");
  require(me.isoline().iso_sigma() >= 0 && std::isfinite(me.isoline().iso_sigma()),
          "config: " + where + ".isoline.iso_sigma must be finite and >= 0");
  require(me.isoline().line_sigma() >= 0 && std::isfinite(me.isoline().line_sigma()),
          "config: " + where + ".isoline.line_sigma must be finite and >= 0");
}

MapElitesEmitter::MapElitesEmitter(const config::MapElites& config, const TaskSpec& spec,
                                   uint64_t seed)
    : batch_size_(static_cast<int>(config.batch_size())),
      initial_population_(config.initial_population() > 0
                              ? static_cast<int>(config.initial_population())
                              : static_cast<int>(config.batch_size())),
      iso_sigma_(static_cast<float>(config.isoline().iso_sigma())),
      line_sigma_(static_cast<float>(config.isoline().line_sigma())),
      lower_(spec.genotype_lower),
      upper_(spec.genotype_upper),
      init_lower_(spec.init_lower),
      init_upper_(spec.init_upper),
      seed_(seed) {}

CandidateBatch MapElitesEmitter::do_ask(uint64_t generation, const Archive& archive) {
  return CandidateBatch::from_genotypes(children(generation, archive));
}

Eigen::MatrixXf MapElitesEmitter::children(uint64_t generation, const Archive& archive) {
  Rng rng(derive_key(seed_, static_cast<uint64_t>(Stream::kVariation), generation));
  const int g = archive.genotype_dim();
  if (archive.filled() == 0) {
    const int n = generation == 0 ? initial_population_ : batch_size_;
    Eigen::MatrixXf x(g, n);
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < g; ++k)
        x(k, j) = init_lower_[k] + (init_upper_[k] - init_lower_[k]) * static_cast<float>(rng.uniform());
    return x;
  }
  const std::vector<int> cells = archive.sample_cells(2 * batch_size_, rng);
  Eigen::MatrixXf p1(g, batch_size_), p2(g, batch_size_);
  for (int j = 0; j < batch_size_; ++j) {
    p1.col(j) = archive.genotypes().col(cells[j]);
    p2.col(j) = archive.genotypes().col(cells[batch_size_ + j]);
  }
  return isoline_variation(p1, p2, iso_sigma_, line_sigma_, lower_, upper_, rng);
}

InsertStats MapElitesEmitter::do_tell(uint64_t /*generation*/, const CandidateBatch& candidates,
                                      const Evaluations& evaluations, Archive& archive) {
  return archive.add(offers(candidates, evaluations));
}

}  // namespace qdfleet
