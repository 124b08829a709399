// A worker's copies of the archive elites that work units name as parents
// (scheduler.parent_references; proto/lcm/parent_genotypes_t.lcm): genotypes, or recipes
// that it rebuilds from their parents when a unit first needs them, or before one of those
// parents is retired (so a worker rebuilds the elites its units name, and those whose
// parents the archive replaces first, not every elite of the run). Entries belong to one
// run and epoch (a resumed master numbers its elites anew) and are checked against the
// digest the unit or the recipe names, so a stale, mixed-up or forged entry is never used:
// it counts as missing, and the worker asks the master for it again. Memory is bounded; the
// oldest entries go first, and an evicted parent is only asked for again. Thread-safe: the
// io thread adds, the pool's threads look up and wait.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

namespace qdfleet {

// An elite as the Iso+LineDD child of two older elites (common/variation/es_noise.h isoline_child).
struct ParentRecipe {
  int64_t parent1 = 0, parent2 = 0;
  float iso_sigma = 0, line_sigma = 0;
  uint64_t key = 0, iso_element = 0, line_element = 0;
  uint64_t digest = 0;  // of the genotype it makes
};

class ParentCache {
 public:
  using Genotype = std::shared_ptr<const std::vector<float>>;

  explicit ParentCache(size_t max_bytes) : max_bytes_(max_bytes) {}

  // Elite `elite` of run (run_id, epoch) has this genotype. An older epoch of the run held
  // is ignored; another run or a newer epoch replaces everything held.
  void add(int64_t run_id, int32_t epoch, int64_t elite, const float* values, size_t dim);
  // Elite `elite` is made by this recipe; rebuilt when a unit needs it or before one of its
  // parents is retired. False (nothing added) unless both parents are older elites (lower
  // ids), as the master numbers them.
  bool add_recipe(int64_t run_id, int32_t epoch, int64_t elite, const ParentRecipe& recipe);
  // The archive replaced these elites: drop them (once the bounds are known: a recipe held
  // may need them).
  void retire(int64_t run_id, int32_t epoch, const std::vector<int64_t>& elites);
  // The master no longer has these elites for anyone: no batch in flight named them when it
  // answered. A later batch may name one again (an elite chosen as a parent anew), so the
  // answer holds only for units the worker had before it: see unknown_marks().
  void mark_unknown(int64_t run_id, int32_t epoch, const std::vector<int64_t>& elites);
  // How many answers mark_unknown has taken so far.
  uint64_t unknown_marks() const;
  // Whether the master said one of `elites` is unknown after `since` = unknown_marks() (taken
  // before the unit asked for them): the unit's generation is complete.
  bool any_unknown(int64_t run_id, int32_t epoch, const std::vector<int64_t>& elites, uint64_t since) const;
  // The task's genotype bounds, for the recipes rebuilt as they come.
  void set_bounds(const std::vector<float>& lower, const std::vector<float>& upper);
  // The genotypes of `elites` with these digests (common/genotype_digest.h) of run
  // (run_id, epoch), in order, rebuilding those held as recipes (clipped to lower/upper,
  // `dim` floats each); empty, with the ones it lacks, cannot rebuild or holds with another
  // digest or size in `missing`, when any is.
  std::vector<Genotype> find(int64_t run_id, int32_t epoch, const std::vector<int64_t>& elites,
                             const std::vector<int64_t>& digests, size_t dim, const float* lower,
                             const float* upper, std::vector<int64_t>& missing);
  // The newest elite any announcement of the run held has named (0: none yet): a unit that
  // names a newer one is ahead of the announcement that brings it.
  int64_t newest_heard(int64_t run_id, int32_t epoch) const;
  // Waits until something is added or `deadline` passes (or stop()).
  void wait(std::chrono::steady_clock::time_point deadline);
  void stop();

  size_t bytes() const;
  uint64_t evicted() const;
  uint64_t digest_mismatches() const;
  uint64_t rebuilt() const;

 private:
  struct Entry {
    Genotype values;  // null while only the recipe is held
    ParentRecipe recipe;
    uint64_t digest;
  };
  static size_t entry_bytes(const Entry& e) { return e.values ? e.values->size() * sizeof(float) : sizeof(Entry); }
  // Switches to (run_id, epoch) if it is newer; false for an older epoch of the run held.
  bool select_run(int64_t run_id, int32_t epoch);
  void insert(int64_t elite, Entry entry);
  void evict_to_fit(int64_t keep);
  // Drops these elites, once the recipes held that name them as parents are rebuilt.
  void retire_held(const std::vector<int64_t>& elites);
  // Drops these elites.
  void erase(const std::vector<int64_t>& elites);
  // The genotype of `elite`, rebuilt (with its missing ancestors) if needed; null if it
  // cannot be.
  Genotype resolve(int64_t elite, size_t dim, const float* lower, const float* upper);

  mutable std::mutex mutex_;
  std::condition_variable added_;
  uint64_t additions_ = 0;
  bool stopping_ = false;
  size_t max_bytes_;
  size_t bytes_ = 0;
  int64_t run_id_ = 0;
  int32_t epoch_ = -1;
  std::unordered_map<int64_t, Entry> entries_;
  std::deque<int64_t> order_;  // oldest first (may name entries gone)
  uint64_t evicted_ = 0;
  uint64_t mismatches_ = 0;
  uint64_t rebuilt_ = 0;
  int64_t newest_ = 0;
  std::vector<float> lower_, upper_;
  std::vector<int64_t> retired_early_;  // retired before the bounds came: erased with them
  // elite -> the recipes held that name it as a parent (some rebuilt or gone since)
  std::unordered_map<int64_t, std::vector<int64_t>> dependents_;
  static constexpr size_t kMaxRetiredEarly = size_t{1} << 20;
  // elite -> unknown_marks_ once it was said (bounded: cleared past kMaxUnknown)
  std::unordered_map<int64_t, uint64_t> unknown_;
  uint64_t unknown_marks_ = 0;
  static constexpr size_t kMaxUnknown = 1 << 16;
};

}  // namespace qdfleet
