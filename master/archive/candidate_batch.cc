#include "master/archive/candidate_batch.h"

#include <algorithm>
#include <stdexcept>
#include <cstdint>

#include "common/variation/child_recipe.h"

namespace qdfleet {

CandidateBatch::CandidateBatch(int genotype_dim) : dim_(genotype_dim) {
  if (genotype_dim < 0) throw std::invalid_argument("CandidateBatch: negative genotype_dim");
}

int CandidateBatch::add_base(const Eigen::Ref<const Eigen::VectorXf>& genotype) {
  if (genotype.size() != dim_) throw std::invalid_argument("CandidateBatch: base of wrong size");
  bases_.insert(bases_.end(), genotype.data(), genotype.data() + dim_);
  return bases() - 1;
}

void CandidateBatch::set_base(int b, const Eigen::Ref<const Eigen::VectorXf>& genotype) {
  if (b < 0 || b >= bases() || genotype.size() != dim_) throw std::invalid_argument("candidate batch: no such base");
  std::copy_n(genotype.data(), dim_, bases_.begin() + static_cast<std::ptrdiff_t>(b) * dim_);
}

void CandidateBatch::add_candidate(int base, float scale, uint64_t noise_key) {
  if (base < 0 || base >= bases()) throw std::invalid_argument("CandidateBatch: unknown base");
  base_index_.push_back(base);
  scale_.push_back(scale);
  noise_key_.push_back(scale == 0.0f ? 0 : noise_key);
  if (!exploration_.empty()) exploration_.push_back(0.0f);
  if (!partner_.empty()) {
    partner_.push_back(-1);
    line_scale_.push_back(0.0f);
    iso_element_.push_back(0);
    line_element_.push_back(0);
  }
}

void CandidateBatch::add_isoline_child(int base, int partner, float iso_sigma, float line_sigma,
                                       uint64_t noise_key, uint64_t iso_element, uint64_t line_element) {
  if (partner < 0 || partner >= bases()) throw std::invalid_argument("CandidateBatch: unknown partner");
  if (lower_.size() != dim_) throw std::logic_error("CandidateBatch: isoline child before set_bounds");
  add_candidate(base, iso_sigma, noise_key);
  if (partner_.empty()) {
    // The arrays exist once a candidate is a child: "no partner" for the ones before it.
    const size_t n = static_cast<size_t>(size());
    partner_.assign(n, -1);
    line_scale_.assign(n, 0.0f);
    iso_element_.assign(n, 0);
    line_element_.assign(n, 0);
  }
  noise_key_.back() = noise_key;  // the line noise comes from the key even when iso_sigma is 0
  partner_.back() = partner;
  line_scale_.back() = line_sigma;
  iso_element_.back() = iso_element;
  line_element_.back() = line_element;
}

void CandidateBatch::set_bounds(const Eigen::VectorXf& lower, const Eigen::VectorXf& upper) {
  if (lower.size() != dim_ || upper.size() != dim_) throw std::invalid_argument("CandidateBatch: bounds of wrong size");
  lower_ = lower;
  upper_ = upper;
}

void CandidateBatch::set_base_elite(int b, int64_t elite_id, uint64_t digest) {
  if (b < 0 || b >= bases()) throw std::invalid_argument("CandidateBatch: no such base");
  const size_t n = static_cast<size_t>(bases());
  if (base_elite_.capacity() < n) {
    base_elite_.reserve(bases_.capacity() / std::max<size_t>(1, static_cast<size_t>(dim_)));
    base_digest_.reserve(base_elite_.capacity());
  }
  base_elite_.resize(n, 0);
  base_digest_.resize(n, 0);
  base_elite_[b] = elite_id;
  base_digest_[b] = digest;
}

EliteRecipe CandidateBatch::recipe_of(int i) const {
  EliteRecipe r;
  if (!is_isoline(i) || base_elite(base_index_[i]) == 0 || base_elite(partner_[i]) == 0) return r;
  r.parent1 = base_elite(base_index_[i]);
  r.parent2 = base_elite(partner_[i]);
  r.iso_sigma = scale_[i];
  r.line_sigma = line_scale_[i];
  r.key = noise_key_[i];
  r.iso_element = iso_element_[i];
  r.line_element = line_element_[i];
  return r;
}

void CandidateBatch::write_genotype(int i, float* out) const {
  ChildRecipe r;
  r.scale = scale_[i];
  r.noise_key = noise_key_[i];
  r.isoline = is_isoline(i);
  if (r.isoline) {
    r.line_scale = line_scale_[i];
    r.iso_element = iso_element_[i];
    r.line_element = line_element_[i];
  }
  rebuild_child(r, base(base_index_[i]), r.isoline ? base(partner_[i]) : nullptr, static_cast<size_t>(dim_),
                lower_.data(), upper_.data(), out);
}

void CandidateBatch::set_exploration(int i, float scale) {
  if (i < 0 || i >= size()) throw std::invalid_argument("CandidateBatch: no such candidate");
  if (exploration_.empty() && scale == 0.0f) return;
  exploration_.resize(static_cast<size_t>(size()), 0.0f);
  exploration_[i] = scale;
}

void CandidateBatch::add_genotype(const Eigen::Ref<const Eigen::VectorXf>& genotype) {
  add_candidate(add_base(genotype));
}

CandidateBatch CandidateBatch::from_genotypes(const Eigen::MatrixXf& genotypes) {
  CandidateBatch b(static_cast<int>(genotypes.rows()));
  const int n = static_cast<int>(genotypes.cols());
  b.bases_.assign(genotypes.data(), genotypes.data() + genotypes.size());
  b.base_index_.resize(n);
  for (int i = 0; i < n; ++i) b.base_index_[i] = i;
  b.scale_.assign(n, 0.0f);
  b.noise_key_.assign(n, 0);
  return b;
}

Eigen::VectorXf CandidateBatch::genotype(int i) const {
  Eigen::VectorXf x(dim_);
  write_genotype(i, x.data());
  return x;
}

Eigen::MatrixXf CandidateBatch::genotypes(int first, int count) const {
  Eigen::MatrixXf x(dim_, count);
  for (int j = 0; j < count; ++j) write_genotype(first + j, x.col(j).data());
  return x;
}

void CandidateBatch::truncate(int n) {
  if (n < 0 || n >= size()) return;
  base_index_.resize(n);
  scale_.resize(n);
  noise_key_.resize(n);
  if (!exploration_.empty()) exploration_.resize(n);
  if (!partner_.empty()) {
    partner_.resize(n);
    line_scale_.resize(n);
    iso_element_.resize(n);
    line_element_.resize(n);
  }
}

CandidateBatch CandidateBatch::repeated(int times) const {
  CandidateBatch out = *this;
  out.base_index_.clear();
  out.scale_.clear();
  out.noise_key_.clear();
  out.exploration_.clear();
  out.partner_.clear();
  out.line_scale_.clear();
  out.iso_element_.clear();
  out.line_element_.clear();
  for (int i = 0; i < size(); ++i)
    for (int t = 0; t < times; ++t) {
      out.base_index_.push_back(base_index_[i]);
      out.scale_.push_back(scale_[i]);
      out.noise_key_.push_back(noise_key_[i]);
      if (!exploration_.empty()) out.exploration_.push_back(exploration_[i]);
      if (!partner_.empty()) {
        out.partner_.push_back(partner_[i]);
        out.line_scale_.push_back(line_scale_[i]);
        out.iso_element_.push_back(iso_element_[i]);
        out.line_element_.push_back(line_element_[i]);
      }
    }
  return out;
}

CandidateBatch CandidateBatch::slice(int first, int count) const {
  CandidateBatch out(dim_);
  out.trajectories_wanted_ = trajectories_wanted_;
  if (lower_.size() == dim_) out.set_bounds(lower_, upper_);
  std::vector<int> slot(static_cast<size_t>(bases()), -1);
  auto base_in_out = [&](int b) {
    int& s = slot[b];
    if (s < 0) {
      s = out.add_base(Eigen::Map<const Eigen::VectorXf>(base(b), dim_));
      if (base_elite(b) != 0) out.set_base_elite(s, base_elite(b), base_digest(b));
    }
    return s;
  };
  for (int i = first; i < first + count; ++i) {
    const int b = base_in_out(base_index_[i]);
    if (is_isoline(i))
      out.add_isoline_child(b, base_in_out(partner_[i]), scale_[i], line_scale_[i], noise_key_[i], iso_element_[i],
                            line_element_[i]);
    else
      out.add_candidate(b, scale_[i], noise_key_[i]);
    out.set_exploration(out.size() - 1, exploration_of(i));
  }
  return out;
}

std::vector<CandidateSpan> split_into_units(const CandidateBatch& batch, int max_count,
                                            int max_bytes, const UnitCost& cost) {
  std::vector<CandidateSpan> spans;
  // in_span[b] == spans.size(): base b is in the unit being filled (a stamp, not a set, so
  // that starting a unit costs nothing).
  std::vector<size_t> in_span(static_cast<size_t>(batch.bases()), SIZE_MAX);
  size_t distinct = 0;
  auto held = [&](int b) { return in_span[b] == spans.size(); };
  auto hold = [&](int b) {
    if (held(b)) return;
    in_span[b] = spans.size();
    ++distinct;
  };
  CandidateSpan cur;
  int64_t bytes = cost.overhead;
  // What base b adds to the unit when it is new there.
  auto base_cost = [&](int b) -> int64_t {
    if (held(b)) return 0;
    return batch.base_elite(b) != 0 && cost.per_elite > 0 ? cost.per_elite : cost.per_base;
  };
  for (int i = 0; i < batch.size(); ++i) {
    const int b = batch.base_of(i), p = batch.partner_of(i);
    const int new_bases = !held(b) + (p >= 0 && p != b && !held(p));
    const int64_t added = cost.per_candidate + (p >= 0 ? cost.per_isoline : 0) + base_cost(b) +
                          (p >= 0 && p != b ? base_cost(p) : 0);
    const bool too_many_bases = distinct + new_bases > static_cast<size_t>(cost.max_bases);
    if (cur.count > 0 && (cur.count >= max_count || bytes + added > max_bytes || too_many_bases)) {
      spans.push_back(cur);  // every base stamp is now of an earlier span
      cur = CandidateSpan{i, 0};
      distinct = 0;
      bytes = cost.overhead;
    }
    bytes += cost.per_candidate + (p >= 0 ? cost.per_isoline : 0) + base_cost(b);
    hold(b);
    if (p >= 0) {
      bytes += base_cost(p);
      hold(p);
    }
    ++cur.count;
  }
  if (cur.count > 0) spans.push_back(cur);
  return spans;
}

}  // namespace qdfleet
