// One generation's candidates as an emitter asks for them. Every candidate is a base
// genotype plus an optional ES perturbation, base + scale * eps(noise_key) (common/variation/es_noise.h),
// or an Iso+LineDD child of two bases, rebuilt from the positions of its noise
// (isoline_child): ES samples share their mean as the base; MAP-Elites' isoline children
// name their parents, which are archive elites; other children are bases of their own with
// scale 0; ME-Sampling's repeats share one recipe. Work units (common/wire/work_unit.h) carry
// the bases they refer to once, or only the elite ids of those the workers hold, and each
// candidate as its recipe, so a sample or a child costs a few dozen bytes on the wire instead
// of a whole genotype, and the master builds only the genotypes the archive keeps.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <vector>

#include "master/archive/archive.h"

namespace qdfleet {

class CandidateBatch {
 public:
  explicit CandidateBatch(int genotype_dim = 0);

  // Room for n bases in all, so that adding them copies each once.
  void reserve_bases(int n) { bases_.reserve(static_cast<size_t>(n) * static_cast<size_t>(dim_)); }
  // Adds a base genotype (genotype_dim values) and returns its index.
  int add_base(const Eigen::Ref<const Eigen::VectorXf>& genotype);
  // Replaces base b (genotype_dim values).
  void set_base(int b, const Eigen::Ref<const Eigen::VectorXf>& genotype);
  // Adds a candidate base + scale * eps(noise_key); scale 0 is the base itself.
  void add_candidate(int base, float scale = 0.0f, uint64_t noise_key = 0);
  // Adds the Iso+LineDD child of bases `base` and `partner` whose noise lies at elements
  // iso_element.. and line_element of stream noise_key (isoline_child), clipped to the
  // bounds set_bounds() gave.
  void add_isoline_child(int base, int partner, float iso_sigma, float line_sigma, uint64_t noise_key,
                         uint64_t iso_element, uint64_t line_element);
  // The genotype bounds isoline children are clipped to (genotype_dim values each).
  void set_bounds(const Eigen::VectorXf& lower, const Eigen::VectorXf& upper);
  // Base b is the archive elite `elite_id` with this genotype digest (Archive::elite_id),
  // so a worker that holds it needs only the id; 0: an anonymous base.
  void set_base_elite(int b, int64_t elite_id, uint64_t digest);
  // Candidate i's recipe as an elite (parent1 0 unless it is an isoline child of elites).
  EliteRecipe recipe_of(int i) const;
  // (Bases added after the last set_base_elite are anonymous.)
  int64_t base_elite(int b) const { return b < static_cast<int>(base_elite_.size()) ? base_elite_[b] : 0; }
  uint64_t base_digest(int b) const { return b < static_cast<int>(base_digest_.size()) ? base_digest_[b] : 0; }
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
  // Of an isoline child: its second parent (-1 for any other candidate), its line sigma and
  // the stream elements of its noise.
  bool is_isoline(int i) const { return !partner_.empty() && partner_[i] >= 0; }
  int partner_of(int i) const { return partner_.empty() ? -1 : partner_[i]; }
  float line_scale_of(int i) const { return partner_.empty() ? 0.0f : line_scale_[i]; }
  uint64_t iso_element_of(int i) const { return partner_.empty() ? 0 : iso_element_[i]; }
  uint64_t line_element_of(int i) const { return partner_.empty() ? 0 : line_element_[i]; }
  const Eigen::VectorXf& lower() const { return lower_; }
  const Eigen::VectorXf& upper() const { return upper_; }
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
  // Writes candidate i's genotype (genotype_dim floats) to out.
  void write_genotype(int i, float* out) const;

  // Each candidate `times` times in a row (ME-Sampling's repeats), sharing the bases.
  CandidateBatch repeated(int times) const;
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
  // Isoline children's recipes, empty while the batch has none; partner_ -1 elsewhere.
  std::vector<int32_t> partner_;
  std::vector<float> line_scale_;
  std::vector<uint64_t> iso_element_;
  std::vector<uint64_t> line_element_;
  Eigen::VectorXf lower_, upper_;
  std::vector<int64_t> base_elite_;  // empty while no base is an elite
  std::vector<uint64_t> base_digest_;
  bool trajectories_wanted_ = true;
};

// What a unit of candidates costs in the format that carries it (common/wire/work_unit.h).
struct UnitCost {
  int overhead = 0;       // bytes of a unit without candidates or bases
  int per_candidate = 0;  // bytes each candidate adds
  int64_t per_base = 0;   // bytes each distinct base adds
  int max_bases = 0;      // distinct bases a unit may hold
  int per_isoline = 0;    // bytes an isoline child adds to per_candidate
  int per_elite = 0;      // bytes each distinct elite base adds (it travels as a reference)
};

// Work-unit boundaries: contiguous spans of at most max_count candidates whose cost stays
// within max_bytes, with at most cost.max_bases distinct bases; a candidate whose bases
// alone are larger goes in a unit of its own.
struct CandidateSpan {
  int first = 0;
  int count = 0;
};
std::vector<CandidateSpan> split_into_units(const CandidateBatch& batch, int max_count,
                                            int max_bytes, const UnitCost& cost);

}  // namespace qdfleet
