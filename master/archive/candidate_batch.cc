#include "master/archive/candidate_batch.h"

#include <stdexcept>
#include <unordered_set>

#include "common/es_noise.h"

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
  perturb(base(base_index_[i]), static_cast<size_t>(dim_), noise_key_[i], scale_[i], x.data());
  return x;
}

Eigen::MatrixXf CandidateBatch::genotypes(int first, int count) const {
  Eigen::MatrixXf x(dim_, count);
  for (int j = 0; j < count; ++j)
    perturb(base(base_index_[first + j]), static_cast<size_t>(dim_), noise_key_[first + j],
            scale_[first + j], x.col(j).data());
  return x;
}

void CandidateBatch::truncate(int n) {
  if (n < 0 || n >= size()) return;
  base_index_.resize(n);
  scale_.resize(n);
  noise_key_.resize(n);
  if (!exploration_.empty()) exploration_.resize(n);
}

CandidateBatch CandidateBatch::slice(int first, int count) const {
  CandidateBatch out(dim_);
  out.trajectories_wanted_ = trajectories_wanted_;
  std::vector<int> slot(static_cast<size_t>(bases()), -1);
  for (int i = first; i < first + count; ++i) {
    int& s = slot[base_index_[i]];
    if (s < 0) s = out.add_base(Eigen::Map<const Eigen::VectorXf>(base(base_index_[i]), dim_));
    out.add_candidate(s, scale_[i], noise_key_[i]);
    out.set_exploration(out.size() - 1, exploration_of(i));
  }
  return out;
}

std::vector<CandidateSpan> split_into_units(const CandidateBatch& batch, int max_count,
                                            int max_bytes, const UnitCost& cost) {
  std::vector<CandidateSpan> spans;
  std::unordered_set<int> bases;
  CandidateSpan cur;
  int64_t bytes = cost.overhead;
  for (int i = 0; i < batch.size(); ++i) {
    const bool new_base = bases.count(batch.base_of(i)) == 0;
    const int64_t added = cost.per_candidate + (new_base ? cost.per_base : 0);
    const bool too_many_bases = new_base && bases.size() >= static_cast<size_t>(cost.max_bases);
    if (cur.count > 0 && (cur.count >= max_count || bytes + added > max_bytes || too_many_bases)) {
      spans.push_back(cur);
      cur = CandidateSpan{i, 0};
      bases.clear();
      bytes = cost.overhead;
    }
    if (bases.insert(batch.base_of(i)).second) bytes += cost.per_base;
    bytes += cost.per_candidate;
    ++cur.count;
  }
  if (cur.count > 0) spans.push_back(cur);
  return spans;
}

}  // namespace qdfleet
