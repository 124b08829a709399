#include "master/emitters/random_search.h"

#include "common/config_error.h"
#include "common/rng.h"

namespace qdfleet {

void RandomSearchEmitter::validate(const Config& config, const std::string& where) {
  require(config.batch_size() >= 1 && config.batch_size() <= 10000000,
          "config: " + where + ".batch_size must be in [1, 1e7]");
}

EmitterFootprint RandomSearchEmitter::footprint(const Config& config, const TaskSpec& /*spec*/) {
  return {config.batch_size(), 0};
}

RandomSearchEmitter::RandomSearchEmitter(const Config& config, const TaskSpec& spec, uint64_t seed)
    : batch_size_(static_cast<int>(config.batch_size())), spec_(spec), seed_(seed) {}

CandidateBatch RandomSearchEmitter::do_ask(uint64_t generation, const Archive& /*archive*/) {
  Rng rng(derive_key(seed_, static_cast<uint64_t>(Stream::kVariation), generation));
  return CandidateBatch::from_genotypes(initial_genotypes(spec_, batch_size_, rng));
}

InsertStats RandomSearchEmitter::do_tell(uint64_t /*generation*/, const CandidateBatch& candidates,
                                         const Evaluations& evaluations, Archive& archive) {
  return archive.add(offers(candidates, evaluations));
}

}  // namespace qdfleet
