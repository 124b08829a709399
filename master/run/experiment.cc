#include "master/run/experiment.h"

#include <chrono>
#include <cmath>
#include <google/protobuf/util/message_differencer.h>

#include "common/clock.h"
#include "common/config_error.h"
#include "common/rng.h"
#include "common/tasks/task_table.h"
#include "master/archive/cvt_cache.h"
#include "master/emitters/emitter_capabilities.h"
#include "master/emitters/registry.h"
#include "master/run/checkpoint.h"
#include "master/run/experiment_config.h"
#include "master/run/memory_estimate.h"

namespace qdfleet {

namespace {

// budget.max_environment_steps needs episodes to count.
void check_budget(const config::ExperimentConfig& config, const TaskSpec& spec) {
  if (config.budget().max_environment_steps() > 0 && spec.episode_length == 0)
    throw ConfigError("config: budget.max_environment_steps: task '" + spec.name +
                      "' runs no episodes (the robot tasks do); use budget.max_evaluations");
}

}  // namespace

std::shared_ptr<const CellLocator> make_locator(const config::ExperimentConfig& config,
                                                const TaskSpec& spec, const SetupOptions& setup) {
  const config::ArchiveConfig& a = config.archive();
  if (a.has_grid()) {
    const std::vector<uint32_t> shape(a.grid().shape().begin(), a.grid().shape().end());
    if (static_cast<int>(shape.size()) != spec.descriptor_dim)
      throw ConfigError("config: archive.grid.shape has " + std::to_string(shape.size()) +
                        " entries but task '" + spec.name + "' has " +
                        std::to_string(spec.descriptor_dim) + " descriptor dimensions");
    return std::make_shared<GridLocator>(shape, spec.descriptor_lower, spec.descriptor_upper);
  }
  if (a.has_cvt()) {
    const uint64_t key = derive_key(config.seed(), static_cast<uint64_t>(Stream::kCvt));
    const int cells = static_cast<int>(a.cvt().cells()), samples = static_cast<int>(a.cvt().samples()),
              iterations = static_cast<int>(a.cvt().max_iterations());
    if (setup.cvt_cache_dir.empty())
      return std::make_shared<CvtLocator>(cells, samples, iterations, spec.descriptor_lower, spec.descriptor_upper,
                                          key, setup.progress);
    CvtCacheResult cached = cached_cvt(setup.cvt_cache_dir, cells, samples, iterations, spec.descriptor_lower,
                                       spec.descriptor_upper, key, setup.progress);
    if (!cached.warning.empty() && setup.warning) setup.warning(cached.warning);
    return cached.locator;
  }
  throw ConfigError("config: archive needs 'grid' or 'cvt'");
}

Experiment Experiment::create(const config::ExperimentConfig& config, const SetupOptions& setup) {
  const auto t0 = std::chrono::steady_clock::now();
  validate_config(config);
  Experiment e;
  e.config = config;
  e.spec = make_task_spec(config.task());
  check_budget(config, e.spec);
  check_memory(estimate_memory(config, e.spec), setup.memory_limit);
  e.archive = std::make_unique<Archive>(make_locator(config, e.spec, setup), e.spec.genotype_dim);
  e.emitter = make_emitter(config.emitter(), e.spec, config.seed());
  e.setup_seconds = seconds_since(t0);
  return e;
}

Experiment Experiment::resume(const checkpoint::Checkpoint& cp,
                              const config::ExperimentConfig& overlay, const SetupOptions& setup) {
  const auto t0 = std::chrono::steady_clock::now();
  validate_checkpoint(cp, "checkpoint");
  config::ExperimentConfig merged = cp.config();
  overlay_config(overlay, merged);
  // Only what does not change the search may differ from the checkpointed run.
  auto differs = [&](const google::protobuf::Message& x, const google::protobuf::Message& y) {
    return !google::protobuf::util::MessageDifferencer::Equals(x, y);
  };
  if (merged.seed() != cp.config().seed() || differs(merged.task(), cp.config().task()) ||
      differs(merged.archive(), cp.config().archive()) ||
      differs(merged.emitter(), cp.config().emitter()) ||
      merged.channel_prefix() != cp.config().channel_prefix())
    throw ConfigError(
        "--resume: seed, task, archive, emitter and channel_prefix cannot change on resume "
        "(only budget, scheduler and output)");
  validate_config(merged);

  if (const std::string key = task_key(merged.task()); cp.has_task_key() && cp.task_key() != key)
    throw ConfigError("checkpoint: written with task '" + cp.task_key() + "', this program has '" + key +
                      "': resume with the build of the plugin that made it (--plugin)");
  Experiment e;
  e.config = merged;
  e.spec = make_task_spec(merged.task());
  check_budget(merged, e.spec);
  check_memory(estimate_memory(merged, e.spec), setup.memory_limit);
  const checkpoint::Archive& ca = cp.archive();
  const int d = e.spec.descriptor_dim, g = e.spec.genotype_dim;
  if (static_cast<int>(ca.descriptor_dim()) != d || static_cast<int>(ca.genotype_dim()) != g)
    throw ConfigError("checkpoint: archive dimensions do not match the task");
  std::shared_ptr<const CellLocator> locator;
  if (merged.archive().has_grid()) {
    locator = make_locator(merged, e.spec);
  } else {
    // Stored centroids: no k-means on resume, and bit-identical cells whatever the build.
    Eigen::MatrixXd c = Eigen::Map<const Eigen::MatrixXd>(ca.centroids().data(), d, ca.cells());
    locator = std::make_shared<CvtLocator>(std::move(c));
  }
  if (locator->cells() != static_cast<int>(ca.cells()))
    throw ConfigError("checkpoint: cell count does not match the archive config");
  e.archive = std::make_unique<Archive>(locator, g);
  for (int i = 0; i < ca.filled_cells_size(); ++i) {
    const int cell = static_cast<int>(ca.filled_cells(i));
    const double* descriptor = ca.descriptors().data() + static_cast<size_t>(i) * d;
    // An elite sits in the cell its descriptor falls in (a corrected archive's too: its
    // cells are those of its median descriptors).
    if (locator->locate(descriptor) != cell)
      throw ConfigError("checkpoint: the elite listed in cell " + std::to_string(cell) +
                        " has a descriptor of cell " + std::to_string(locator->locate(descriptor)));
    e.archive->restore_cell(cell, ca.fitness(i), descriptor,
                            ca.genotypes().data() + static_cast<size_t>(i) * g);
  }
  e.emitter = make_emitter(merged.emitter(), e.spec, merged.seed());
  e.emitter->load_state(cp.emitter_state());
  if (HasAttachments* holder = capability<HasAttachments>(*e.emitter))
    holder->load_attachments({cp.attachments().begin(), cp.attachments().end()});
  else if (cp.attachments_size() > 0)
    throw ConfigError("checkpoint: " + std::to_string(cp.attachments_size()) +
                      " attachments to the emitter's state, which has none (another config?)");
  e.run_id = cp.run_id();
  e.quarantined = cp.quarantined();
  e.epoch = cp.epoch() + 1;
  e.generation = cp.generation();
  e.evaluations = cp.evaluations();
  e.paper_evaluations = cp.paper_evaluations();
  e.environment_steps = cp.environment_steps();
  e.loop_seconds = cp.loop_seconds();
  e.setup_seconds = seconds_since(t0);
  return e;
}

uint64_t Experiment::remaining_evaluations() const {
  const uint64_t max_e = config.budget().max_evaluations();
  const uint64_t max_g = config.budget().max_generations();
  if (max_g > 0 && generation >= max_g) return 0;
  const uint64_t max_s = config.budget().max_environment_steps();
  if (max_s > 0 && environment_steps >= max_s) return 0;
  if (max_e == 0) return UINT64_MAX;
  return evaluations >= max_e ? 0 : max_e - evaluations;
}

bool Experiment::finished() const { return remaining_evaluations() == 0; }

checkpoint::Checkpoint Experiment::to_checkpoint() const {
  checkpoint::Checkpoint cp;
  cp.set_format_version(kCheckpointFormat);
  *cp.mutable_config() = config;
  cp.set_run_id(run_id);
  cp.set_quarantined(quarantined);
  cp.set_epoch(epoch);
  cp.set_generation(generation);
  cp.set_evaluations(evaluations);
  cp.set_paper_evaluations(paper_evaluations);
  cp.set_environment_steps(environment_steps);
  if (const std::string key = task_key(config.task()); key != config.task().name()) cp.set_task_key(key);
  cp.set_loop_seconds(loop_seconds);
  cp.set_emitter_state(emitter->save_state());
  if (const HasAttachments* holder = capability<HasAttachments>(*emitter))
    for (std::string& attachment : holder->save_attachments()) cp.add_attachments(std::move(attachment));
  checkpoint::Archive* a = cp.mutable_archive();
  const int d = archive->descriptor_dim(), g = archive->genotype_dim();
  a->set_cells(static_cast<uint32_t>(archive->cells()));
  a->set_descriptor_dim(static_cast<uint32_t>(d));
  a->set_genotype_dim(static_cast<uint32_t>(g));
  const Eigen::MatrixXd& c = archive->locator().centroids();
  a->mutable_centroids()->Add(c.data(), c.data() + c.size());
  const std::vector<int>& cells = archive->selection_order();
  a->mutable_filled_cells()->Reserve(static_cast<int>(cells.size()));
  a->mutable_fitness()->Reserve(static_cast<int>(cells.size()));
  a->mutable_descriptors()->Reserve(static_cast<int>(cells.size()) * d);
  a->mutable_genotypes()->Reserve(static_cast<int>(cells.size()) * g);
  for (int cell : cells) {
    a->add_filled_cells(static_cast<uint32_t>(cell));
    a->add_fitness(archive->fitness()[cell]);
    const double* dp = archive->descriptors().col(cell).data();
    a->mutable_descriptors()->Add(dp, dp + d);
    const float* gp = archive->genotypes().col(cell).data();
    a->mutable_genotypes()->Add(gp, gp + g);
  }
  return cp;
}

}  // namespace qdfleet
