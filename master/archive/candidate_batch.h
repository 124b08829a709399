// One generation's candidates as an emitter asks for them. Every candidate is a base
// genotype plus an optional ES perturbation, base + scale * eps(noise_key) (common/es_noise.h):
// MAP-Elites children are bases of their own with scale 0; ES samples share their mean as
// the base; ME-Sampling's repeats share one base. Work units (common/wire/work_unit.h) carry
// the bases they refer to once and each candidate as (base, scale, key), so an ES sample
// costs 22 bytes on the wire instead of a whole genotype, and the master never has to hold
// every sample's genotype.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <vector>

namespace qdfleet {

class CandidateBatch {
 public:
  explicit CandidateBatch(int genotype_dim = 0);

  // Adds a base genotype (genotype_dim values) and returns its index.
  int add_base(const Eigen::Ref<const Eigen::VectorXf>& genotype);
  // Replaces base b (genotype_dim values).
  void set_base(int b, const Eigen::Ref<const Eigen::VectorXf>& genotype);
  // Adds a candidate base + scale * eps(noise_key); scale 0 is the base itself.
  void add_candidate(int base, float scale = 0.0f, uint64_t noise_key = 0);
  // add_base + add_candidate: an explicit genotype.
  void add_genotype(const Eigen::Ref<const Eigen::VectorXf>& genotype);
  // Each column an explicit candidate.
  static CandidateBatch from_genotypes(const Eigen::MatrixXf& genotypes);

  int size() const { return static_cast<int>(base_index_.size()); }
  int genotype_dim() const { return dim_; }
  int bases() const { return static_cast<int>(bases_.size() / static_cast<size_t>(std::max(dim_, 1))); }
  const float* base(int b) const { return bases_.data() + static_cast<size_t>(b) * dim_; }
  int base_of(int i) const { return base_index_[i]; }
  float scale_of(int i) const { return scale_[i]; }
  uint64_t noise_key_of(int i) const { return noise_key_[i]; }
  // Candidate i's episode explores with noise scale `scale` (the deep-RL agents' training
  // rollouts: proto/lcm/eval_batch_t.lcm); 0, the default, evaluates it as it is.
  void set_exploration(int i, float scale);
  float exploration_of(int i) const { return exploration_.empty() ? 0.0f : exploration_[i]; }
  // Whether the emitter, when it wants trajectories at all (Emitter::wants_trajectories),
  // needs this batch's: a batch whose trajectories it would discard (PBT-ME's evaluations)
  // says no, so the workers send none.
  void set_trajectories_wanted(bool wanted) { trajectories_wanted_ = wanted; }
  bool trajectories_wanted() const { return trajectories_wanted_; }

  // The genotype of candidate i, rebuilt exactly as a worker rebuilds it.
  Eigen::VectorXf genotype(int i) const;
  // Genotypes of candidates [first, first + count), genotype_dim x count.
  Eigen::MatrixXf genotypes(int first, int count) const;
  Eigen::MatrixXf genotypes() const { return genotypes(0, size()); }

  // Keeps the first n candidates (the budget cut); bases stay.
  void truncate(int n);
  // Candidates [first, first + count) as a batch of their own (bases they use only).
  CandidateBatch slice(int first, int count) const;

 private:
  int dim_;
  std::vector<float> bases_;  // bases() x genotype_dim, base-major
  std::vector<int32_t> base_index_;
  std::vector<float> scale_;
  std::vector<uint64_t> noise_key_;
  std::vector<float> exploration_;  // empty while no candidate explores
  bool trajectories_wanted_ = true;
};

// What a unit of candidates costs in the format that carries it (common/wire/work_unit.h).
struct UnitCost {
  int overhead = 0;       // bytes of a unit without candidates or bases
  int per_candidate = 0;  // bytes each candidate adds
  int64_t per_base = 0;   // bytes each distinct base adds
  int max_bases = 0;      // distinct bases a unit may hold
};

// Work-unit boundaries: contiguous spans of at most max_count candidates whose cost stays
// within max_bytes, with at most cost.max_bases distinct bases; a candidate whose base
// alone is larger goes in a unit of its own.
struct CandidateSpan {
  int first = 0;
  int count = 0;
};
std::vector<CandidateSpan> split_into_units(const CandidateBatch& batch, int max_count,
                                            int max_bytes, const UnitCost& cost);

}  // namespace qdfleet
