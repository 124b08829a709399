#include "worker/parent_handler.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace qdfleet {

namespace {
// How long a unit waits for an announcement it is ahead of before asking for its parents.
constexpr auto kAheadWait = std::chrono::milliseconds(50);
// Most elites one request asks for, and most bytes of genotypes (the rest at its next
// request): a worker slow to read its socket must not be sent more than its buffer holds.
constexpr size_t kMaxMissingAsked = 256;
constexpr size_t kMaxMissingBytesAsked = size_t{1} << 20;
}  // namespace

ParentHandler::ParentHandler(size_t max_bytes, double wait_s, Hooks hooks)
    : cache_(max_bytes), max_bytes_(max_bytes), wait_s_(wait_s), hooks_(std::move(hooks)) {}

bool ParentHandler::well_formed(const qdwire::parent_genotypes_t& m) {
  bool ok = m.genotype_dim > 0 && m.count >= 0 && m.n_recipes >= 0 &&
            m.n_values == static_cast<int64_t>(m.count) * m.genotype_dim;
  for (int i = 0; ok && i < m.count; ++i) ok = m.elite[i] > 0;
  for (int k = 0; ok && k < m.n_values; ++k) ok = std::isfinite(m.values[k]);
  for (int r = 0; ok && r < m.n_recipes; ++r)
    ok = std::isfinite(m.recipe_iso_sigma[r]) && std::isfinite(m.recipe_line_sigma[r]) && m.recipe_elite[r] > 0;
  return ok;
}

void ParentHandler::reject() {
  ++rejected_;
  hooks_.warn("parents", "rejected a malformed parent announcement");
}

void ParentHandler::add(const qdwire::parent_genotypes_t& m) {
  const size_t g = static_cast<size_t>(m.genotype_dim);
  for (int i = 0; i < m.count; ++i)
    cache_.add(m.run_id, m.epoch, m.elite[i], m.values.data() + static_cast<size_t>(i) * g, g);
  for (int r = 0; r < m.n_recipes; ++r) {
    ParentRecipe recipe;
    recipe.parent1 = m.recipe_parent1[r];
    recipe.parent2 = m.recipe_parent2[r];
    recipe.iso_sigma = m.recipe_iso_sigma[r];
    recipe.line_sigma = m.recipe_line_sigma[r];
    recipe.key = static_cast<uint64_t>(m.recipe_key[r]);
    recipe.iso_element = static_cast<uint64_t>(m.recipe_iso_element[r]);
    recipe.line_element = static_cast<uint64_t>(m.recipe_line_element[r]);
    recipe.digest = static_cast<uint64_t>(m.recipe_digest[r]);
    if (!cache_.add_recipe(m.run_id, m.epoch, m.recipe_elite[r], recipe)) {
      ++rejected_;
      hooks_.warn("parents", "rejected a parent recipe whose parents are not older elites");
    }
  }
  cache_.retire(m.run_id, m.epoch, m.retired);
  cache_.mark_unknown(m.run_id, m.epoch, m.unknown);
  const uint64_t evicted = cache_.evicted();
  if (evicted > evicted_warned_) {
    evicted_warned_ = evicted;
    hooks_.warn("parent-cache", "the parent cache is full (" + std::to_string(max_bytes_ >> 20) + " MB; " +
                                    std::to_string(evicted) +
                                    " parents dropped, to be asked for again): give it more with --parent-cache-mb");
  }
}

std::vector<ParentCache::Genotype> ParentHandler::of_unit(const qdwire::eval_batch_t& unit, const float* lower,
                                                          const float* upper) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const auto give_up = start + std::chrono::microseconds(static_cast<int64_t>(wait_s_ * 1e6));
  // The master announces parents before the units that name them, but they travel on
  // different sockets and a busy worker may not have read the announcement yet: a unit that
  // names elites newer than any heard waits kAheadWait before asking; one whose parents
  // should be here (lost, evicted) asks at once, a round trip being far shorter than any
  // wait. While answers keep arriving it does not ask again; kQuietWait after the last one
  // it asks for what is still missing. Asking again is cheap (what is missing comes back on
  // the worker's own address), so the waits are short: a lossy network costs round trips.
  constexpr double kFirstBackoffS = 0.005, kLastBackoffS = 0.04;
  constexpr auto kQuietWait = std::chrono::milliseconds(5);
  double backoff_s = kFirstBackoffS;
  auto next_ask = start;
  bool ahead_checked = false;
  // The master's "unknown" answers before this unit asked may be about an older unit.
  const uint64_t unknown_before = cache_.unknown_marks();
  size_t missing_before = SIZE_MAX;
  std::vector<int64_t> missing;
  for (;;) {
    std::vector<ParentCache::Genotype> found =
        cache_.find(unit.run_id, unit.epoch, unit.parent_elite, unit.parent_digest,
                    static_cast<size_t>(unit.genotype_dim), lower, upper, missing);
    if (missing.empty()) return found;
    const auto now = Clock::now();
    if (missing.size() < missing_before && missing_before != SIZE_MAX) {
      next_ask = now + kQuietWait;
      backoff_s = kFirstBackoffS;
    }
    missing_before = missing.size();
    if (hooks_.stopping()) throw std::runtime_error("the worker is stopping");
    if (cache_.any_unknown(unit.run_id, unit.epoch, missing, unknown_before)) throw LateUnit();
    if (!ahead_checked) {
      ahead_checked = true;
      if (*std::max_element(missing.begin(), missing.end()) > cache_.newest_heard(unit.run_id, unit.epoch))
        next_ask = start + kAheadWait;
    }
    if (now >= give_up) {
      ++missing_units_;
      throw std::runtime_error(std::to_string(missing.size()) + " of the unit's " +
                               std::to_string(unit.n_parent_refs) + " parents never arrived (first: elite " +
                               std::to_string(missing.front()) + ")");
    }
    if (now >= next_ask) {
      const size_t bytes_each = 4 * std::max<size_t>(1, static_cast<size_t>(unit.genotype_dim));
      const size_t most = std::clamp<size_t>(kMaxMissingBytesAsked / bytes_each, 1, kMaxMissingAsked);
      if (missing.size() > most) missing.resize(most);
      ++requests_;
      asked_ += static_cast<int64_t>(missing.size());
      hooks_.ask(missing);
      next_ask = now + std::chrono::microseconds(static_cast<int64_t>(backoff_s * 1e6));
      backoff_s = std::min(kLastBackoffS, 2 * backoff_s);
    }
    cache_.wait(std::min(next_ask, give_up));
  }
}

}  // namespace qdfleet
