#include "worker/parent_cache.h"

#include <algorithm>

#include "common/variation/es_noise.h"
#include "common/genotype_digest.h"

namespace qdfleet {

bool ParentCache::select_run(int64_t run_id, int32_t epoch) {
  if (run_id == run_id_ && epoch < epoch_) return false;
  if (run_id != run_id_ || epoch != epoch_) {
    entries_.clear();
    order_.clear();
    unknown_.clear();
    retired_early_.clear();
    dependents_.clear();
    newest_ = 0;
    bytes_ = 0;
    run_id_ = run_id;
    epoch_ = epoch;
  }
  return true;
}

void ParentCache::insert(int64_t elite, Entry entry) {
  newest_ = std::max(newest_, elite);
  auto it = entries_.find(elite);
  if (it != entries_.end()) {
    bytes_ -= entry_bytes(it->second);
    it->second = std::move(entry);
  } else {
    it = entries_.emplace(elite, std::move(entry)).first;
    order_.push_back(elite);
  }
  bytes_ += entry_bytes(it->second);
  evict_to_fit(elite);
  ++additions_;
  if (order_.size() > 2 * entries_.size() + 1024) {
    // Drop the places of entries retired or replaced since.
    std::deque<int64_t> kept;
    std::unordered_map<int64_t, bool> placed;
    for (int64_t e : order_)
      if (entries_.count(e) > 0 && !placed[e]) {
        placed[e] = true;
        kept.push_back(e);
      }
    order_.swap(kept);
  }
}

void ParentCache::evict_to_fit(int64_t keep) {
  // Every entry has a place in order_, so this ends: at worst with `keep` alone.
  while (bytes_ > max_bytes_ && !order_.empty()) {
    const int64_t oldest = order_.front();
    order_.pop_front();
    const auto old = entries_.find(oldest);
    if (old == entries_.end()) continue;
    if (oldest == keep) {
      order_.push_back(oldest);
      if (order_.size() == 1) return;
      continue;
    }
    bytes_ -= entry_bytes(old->second);
    entries_.erase(old);
    ++evicted_;
  }
}

void ParentCache::add(int64_t run_id, int32_t epoch, int64_t elite, const float* values, size_t dim) {
  auto genotype = std::make_shared<const std::vector<float>>(values, values + dim);
  const uint64_t digest = genotype_digest(values, dim);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!select_run(run_id, epoch) || dim * sizeof(float) > max_bytes_) return;
    insert(elite, Entry{std::move(genotype), ParentRecipe{}, digest});
  }
  added_.notify_all();
}

bool ParentCache::add_recipe(int64_t run_id, int32_t epoch, int64_t elite, const ParentRecipe& recipe) {
  if (recipe.parent1 < 1 || recipe.parent2 < 1 || recipe.parent1 >= elite || recipe.parent2 >= elite) return false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!select_run(run_id, epoch)) return true;
    const auto held = entries_.find(elite);
    // A genotype already held with that digest is worth more than a recipe.
    if (held != entries_.end() && held->second.values && held->second.digest == recipe.digest) return true;
    insert(elite, Entry{nullptr, recipe, recipe.digest});
    // Rebuilt when a unit needs it, or when a parent is retired (retire): a worker rebuilds
    // the elites its own units name, not every elite of the run.
    for (const int64_t parent : {recipe.parent1, recipe.parent2}) {
      std::vector<int64_t>& children = dependents_[parent];
      if (!children.empty() && children.back() == elite) continue;  // both parents the same
      // A parent the archive keeps long collects many children: forget those rebuilt or gone.
      if (children.size() >= 64 && (children.size() & (children.size() - 1)) == 0)
        children.erase(std::remove_if(children.begin(), children.end(),
                                      [&](int64_t c) {
                                        const auto e = entries_.find(c);
                                        return e == entries_.end() || e->second.values != nullptr;
                                      }),
                       children.end());
      children.push_back(elite);
    }
  }
  added_.notify_all();
  return true;
}

void ParentCache::retire(int64_t run_id, int32_t epoch, const std::vector<int64_t>& elites) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (run_id != run_id_ || epoch != epoch_) return;
  if (lower_.empty()) {
    // The recipes held cannot be rebuilt before the bounds come (with the first unit): their
    // parents stay until then.
    retired_early_.insert(retired_early_.end(), elites.begin(), elites.end());
    if (retired_early_.size() <= kMaxRetiredEarly) return;
    erase(retired_early_);
    retired_early_.clear();
    return;
  }
  retire_held(elites);
}

void ParentCache::retire_held(const std::vector<int64_t>& elites) {
  for (int64_t elite : elites) {
    // The recipes still held that need it are rebuilt before it goes.
    const auto children = dependents_.find(elite);
    if (children == dependents_.end()) continue;
    const std::vector<int64_t> waiting = std::move(children->second);
    dependents_.erase(children);
    for (int64_t child : waiting) {
      const auto c = entries_.find(child);
      if (c != entries_.end() && !c->second.values) resolve(child, lower_.size(), lower_.data(), upper_.data());
    }
  }
  erase(elites);
}

void ParentCache::erase(const std::vector<int64_t>& elites) {
  for (int64_t elite : elites) {
    dependents_.erase(elite);
    const auto it = entries_.find(elite);
    if (it == entries_.end()) continue;
    bytes_ -= entry_bytes(it->second);
    entries_.erase(it);  // its place in order_ goes when it comes up
  }
}

void ParentCache::mark_unknown(int64_t run_id, int32_t epoch, const std::vector<int64_t>& elites) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (run_id != run_id_ || epoch != epoch_ || elites.empty()) return;
    if (unknown_.size() + elites.size() > kMaxUnknown) unknown_.clear();
    ++unknown_marks_;
    for (int64_t elite : elites) unknown_[elite] = unknown_marks_;
    ++additions_;
  }
  added_.notify_all();
}

int64_t ParentCache::newest_heard(int64_t run_id, int32_t epoch) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return run_id == run_id_ && epoch == epoch_ ? newest_ : 0;
}

uint64_t ParentCache::unknown_marks() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return unknown_marks_;
}

bool ParentCache::any_unknown(int64_t run_id, int32_t epoch, const std::vector<int64_t>& elites,
                              uint64_t since) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (run_id != run_id_ || epoch != epoch_) return false;
  for (int64_t elite : elites) {
    const auto it = unknown_.find(elite);
    if (it != unknown_.end() && it->second > since) return true;
  }
  return false;
}

void ParentCache::set_bounds(const std::vector<float>& lower, const std::vector<float>& upper) {
  std::lock_guard<std::mutex> lock(mutex_);
  const bool first = lower_.empty();
  lower_ = lower;
  upper_ = upper;
  if (!first || lower_.empty()) return;
  // What was retired before the bounds goes now, once the recipes that need it are rebuilt.
  std::vector<int64_t> retired;
  retired.swap(retired_early_);
  retire_held(retired);
}

ParentCache::Genotype ParentCache::resolve(int64_t elite, size_t dim, const float* lower, const float* upper) {
  // Depth first over the recipes still to rebuild; parents are older than their children,
  // so there is no cycle and the stack is at most as deep as the entries are many.
  std::vector<int64_t> stack{elite};
  while (!stack.empty()) {
    const auto it = entries_.find(stack.back());
    if (it == entries_.end()) return nullptr;
    Entry& e = it->second;
    if (e.values) {
      stack.pop_back();
      continue;
    }
    const auto p1 = entries_.find(e.recipe.parent1), p2 = entries_.find(e.recipe.parent2);
    if (p1 == entries_.end() || p2 == entries_.end() || lower == nullptr || upper == nullptr) return nullptr;
    if (!p1->second.values) {
      stack.push_back(p1->first);
      continue;
    }
    if (!p2->second.values) {
      stack.push_back(p2->first);
      continue;
    }
    if (p1->second.values->size() != dim || p2->second.values->size() != dim) return nullptr;
    auto child = std::make_shared<std::vector<float>>(dim);
    isoline_child(p1->second.values->data(), p2->second.values->data(), dim, e.recipe.key, e.recipe.iso_element,
                  e.recipe.iso_sigma, e.recipe.line_element, e.recipe.line_sigma, lower, upper, child->data());
    if (genotype_digest(child->data(), dim) != e.digest) {
      // A forged recipe, or one rebuilt from wrong parents: never used.
      ++mismatches_;
      bytes_ -= entry_bytes(e);
      entries_.erase(it);
      return nullptr;
    }
    bytes_ -= entry_bytes(e);
    e.values = std::move(child);
    bytes_ += entry_bytes(e);
    ++rebuilt_;
    stack.pop_back();
  }
  evict_to_fit(elite);
  const auto it = entries_.find(elite);
  return it == entries_.end() ? nullptr : it->second.values;
}

std::vector<ParentCache::Genotype> ParentCache::find(int64_t run_id, int32_t epoch,
                                                     const std::vector<int64_t>& elites,
                                                     const std::vector<int64_t>& digests, size_t dim,
                                                     const float* lower, const float* upper,
                                                     std::vector<int64_t>& missing) {
  missing.clear();
  std::vector<Genotype> out;
  out.reserve(elites.size());
  std::lock_guard<std::mutex> lock(mutex_);
  const bool ours = run_id == run_id_ && epoch == epoch_;
  for (size_t r = 0; r < elites.size(); ++r) {
    Genotype g = ours ? resolve(elites[r], dim, lower, upper) : nullptr;
    if (!g) {
      missing.push_back(elites[r]);
      continue;
    }
    if (entries_.at(elites[r]).digest != static_cast<uint64_t>(digests[r]) || g->size() != dim) {
      ++mismatches_;
      missing.push_back(elites[r]);
      continue;
    }
    out.push_back(std::move(g));
  }
  if (!missing.empty()) out.clear();
  return out;
}

void ParentCache::wait(std::chrono::steady_clock::time_point deadline) {
  std::unique_lock<std::mutex> lock(mutex_);
  const uint64_t seen = additions_;
  added_.wait_until(lock, deadline, [&] { return stopping_ || additions_ != seen; });
}

void ParentCache::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  added_.notify_all();
}

size_t ParentCache::bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bytes_;
}

uint64_t ParentCache::evicted() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return evicted_;
}

uint64_t ParentCache::digest_mismatches() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return mismatches_;
}

uint64_t ParentCache::rebuilt() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return rebuilt_;
}

}  // namespace qdfleet
