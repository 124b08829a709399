#include "common/wire/work_unit.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "common/variation/child_recipe.h"
#include "common/genotype_digest.h"
#include "common/rng.h"
#include "common/wire/own_address.h"
#include "common/wire/transport.h"

namespace qdfleet {

WorkUnitWriter::WorkUnitWriter(int64_t run_id, int32_t epoch, const std::string& task_config,
                               int genotype_dim) {
  unit_.run_id = run_id;
  unit_.epoch = epoch;
  unit_.task_config_size = static_cast<int32_t>(task_config.size());
  unit_.task_config.assign(task_config.begin(), task_config.end());
  unit_.genotype_dim = genotype_dim;
  begin(0, 0, 0, 0);
}

void WorkUnitWriter::begin(int64_t unit_id, int64_t generation, int64_t first_index,
                           int64_t worker_seq) {
  unit_.unit_id = unit_id;
  unit_.generation = generation;
  unit_.first_index = first_index;
  unit_.worker_seq = worker_seq;
  unit_.n_bases = 0;
  unit_.n_base_values = 0;
  unit_.bases.clear();
  unit_.n_parent_refs = 0;
  unit_.parent_elite.clear();
  unit_.parent_digest.clear();
  unit_.count = 0;
  unit_.base_index.clear();
  unit_.noise_scale.clear();
  unit_.noise_key.clear();
  unit_.episode_seeds.clear();
  unit_.n_line = 0;
  unit_.partner_index.clear();
  unit_.line_scale.clear();
  unit_.iso_element.clear();
  unit_.line_element.clear();
  unit_.trajectory_chunk_rows = trajectory_chunk_rows_;
  unit_.reply_address = reply_address_;
  unit_.n_exploration = 0;
  unit_.exploration.clear();
  exploring_ = false;
  for (int id : base_ids_) slot_[id] = kNoSlot;
  base_ids_.clear();
  base_slot_.clear();
  partner_slot_.clear();
}

int WorkUnitWriter::slot(const Base& base) {
  if (base.id < 0) throw std::invalid_argument("work unit: negative base id");
  if (static_cast<size_t>(base.id) >= slot_.size()) slot_.resize(static_cast<size_t>(base.id) + 1, kNoSlot);
  if (slot_[base.id] != kNoSlot) return slot_[base.id];
  if (base_ids_.size() >= static_cast<size_t>(work_unit::kMaxBases))
    throw std::length_error("work unit: more than 32,767 bases");
  int s;
  if (parent_refs_ && base.elite > 0) {
    s = -1 - unit_.n_parent_refs;
    unit_.parent_elite.push_back(base.elite);
    unit_.parent_digest.push_back(static_cast<int64_t>(base.digest));
    unit_.n_parent_refs += 1;
  } else {
    s = unit_.n_bases;
    unit_.bases.insert(unit_.bases.end(), base.values, base.values + unit_.genotype_dim);
    unit_.n_bases += 1;
    unit_.n_base_values += unit_.genotype_dim;
  }
  slot_[base.id] = s;
  base_ids_.push_back(base.id);
  return s;
}

int16_t WorkUnitWriter::unit_index(int s) const {
  return static_cast<int16_t>(s >= 0 ? s : unit_.n_bases + (-1 - s));
}

void WorkUnitWriter::append(int base_slot, float scale, uint64_t noise_key, int64_t episode_seed,
                            float exploration) {
  base_slot_.push_back(base_slot);
  unit_.noise_scale.push_back(scale);
  unit_.noise_key.push_back(static_cast<int64_t>(noise_key));
  unit_.episode_seeds.push_back(episode_seed);
  unit_.count += 1;
  // The array exists once a candidate explores: zeros for the ones before it.
  if (exploration != 0.0f && !exploring_) {
    exploring_ = true;
    unit_.exploration.assign(static_cast<size_t>(unit_.count - 1), 0.0f);
  }
  if (exploring_) unit_.exploration.push_back(exploration);
  unit_.n_exploration = exploring_ ? unit_.count : 0;
}

void WorkUnitWriter::add(int base_id, const float* base, float scale, uint64_t noise_key,
                         int64_t episode_seed, float exploration) {
  append(slot(Base{base_id, base}), scale, noise_key, episode_seed, exploration);
  if (!partner_slot_.empty()) {
    partner_slot_.push_back(kNoPartner);
    unit_.line_scale.push_back(0.0f);
    unit_.iso_element.push_back(0);
    unit_.line_element.push_back(0);
  }
}

void WorkUnitWriter::add_isoline(const Base& base, const Base& partner, float iso_sigma, float line_sigma,
                                 uint64_t noise_key, uint64_t iso_element, uint64_t line_element,
                                 int64_t episode_seed) {
  const int b = slot(base);
  const int p = slot(partner);
  if (partner_slot_.empty() && unit_.count > 0) {
    // The arrays exist once a candidate is a child: "no partner" for the ones before it.
    partner_slot_.assign(static_cast<size_t>(unit_.count), kNoPartner);
    unit_.line_scale.assign(static_cast<size_t>(unit_.count), 0.0f);
    unit_.iso_element.assign(static_cast<size_t>(unit_.count), 0);
    unit_.line_element.assign(static_cast<size_t>(unit_.count), 0);
  }
  append(b, iso_sigma, noise_key, episode_seed, 0.0f);
  partner_slot_.push_back(p);
  unit_.line_scale.push_back(line_sigma);
  unit_.iso_element.push_back(static_cast<int64_t>(iso_element));
  unit_.line_element.push_back(static_cast<int64_t>(line_element));
}

const qdwire::eval_batch_t& WorkUnitWriter::unit() {
  unit_.base_index.resize(base_slot_.size());
  for (size_t i = 0; i < base_slot_.size(); ++i) unit_.base_index[i] = unit_index(base_slot_[i]);
  unit_.n_line = partner_slot_.empty() ? 0 : unit_.count;
  unit_.partner_index.resize(partner_slot_.size());
  for (size_t i = 0; i < partner_slot_.size(); ++i)
    unit_.partner_index[i] = partner_slot_[i] == kNoPartner ? int16_t{-1} : unit_index(partner_slot_[i]);
  unit_.utime = utime_now();
  return unit_;
}

bool well_formed(const qdwire::eval_batch_t& unit) {
  if (unit.count < 0 || unit.genotype_dim < 0 || unit.n_bases < 0 || unit.n_parent_refs < 0 ||
      unit.trajectory_chunk_rows < 0 ||
      unit.n_base_values != static_cast<int64_t>(unit.n_bases) * unit.genotype_dim ||
      static_cast<int64_t>(unit.n_bases) + unit.n_parent_refs > work_unit::kMaxBases)
    return false;
  const int bases = unit.n_bases + unit.n_parent_refs;
  for (int i = 0; i < unit.count; ++i)
    if (unit.base_index[i] < 0 || unit.base_index[i] >= bases || !std::isfinite(unit.noise_scale[i]))
      return false;
  for (int r = 0; r < unit.n_parent_refs; ++r)
    if (unit.parent_elite[r] < 1) return false;
  if (unit.n_line != 0 && unit.n_line != unit.count) return false;
  for (int i = 0; i < unit.n_line; ++i)
    if (unit.partner_index[i] < -1 || unit.partner_index[i] >= bases || !std::isfinite(unit.line_scale[i]))
      return false;
  if (unit.n_exploration != 0 && (unit.n_exploration != unit.count || unit.trajectory_chunk_rows == 0)) return false;
  for (int i = 0; i < unit.n_exploration; ++i)
    if (!(unit.exploration[i] >= 0 && unit.exploration[i] <= work_unit::kMaxExploration)) return false;
  return unit.reply_address.empty() || valid_own_address(unit.reply_address);
}

bool has_isoline_children(const qdwire::eval_batch_t& unit) {
  for (int i = 0; i < unit.n_line; ++i)
    if (unit.partner_index[i] >= 0) return true;
  return false;
}

void rebuild_genotypes(const qdwire::eval_batch_t& unit, int first, int count, float* out,
                       const std::vector<const float*>& parents, const float* lower, const float* upper) {
  const size_t g = static_cast<size_t>(unit.genotype_dim);
  auto base = [&](int b) {
    return b < unit.n_bases ? unit.bases.data() + static_cast<size_t>(b) * g : parents.at(b - unit.n_bases);
  };
  for (int j = 0; j < count; ++j) {
    const int i = first + j;
    float* x = out + static_cast<size_t>(j) * g;
    ChildRecipe r;
    r.scale = unit.noise_scale[i];
    r.noise_key = static_cast<uint64_t>(unit.noise_key[i]);
    r.isoline = unit.n_line > 0 && unit.partner_index[i] >= 0;
    if (r.isoline) {
      r.line_scale = unit.line_scale[i];
      r.iso_element = static_cast<uint64_t>(unit.iso_element[i]);
      r.line_element = static_cast<uint64_t>(unit.line_element[i]);
    }
    rebuild_child(r, base(unit.base_index[i]), r.isoline ? base(unit.partner_index[i]) : nullptr, g, lower, upper, x);
  }
}

std::vector<uint64_t> base_digests(const qdwire::eval_batch_t& unit) {
  std::vector<uint64_t> digests;
  digests.reserve(static_cast<size_t>(unit.n_bases + unit.n_parent_refs));
  const size_t g = static_cast<size_t>(unit.genotype_dim);
  for (int b = 0; b < unit.n_bases; ++b) digests.push_back(genotype_digest(unit.bases.data() + b * g, g));
  for (int r = 0; r < unit.n_parent_refs; ++r) digests.push_back(static_cast<uint64_t>(unit.parent_digest[r]));
  return digests;
}

uint64_t recipe_identity(const qdwire::eval_batch_t& unit, const std::vector<uint64_t>& base_digests, int i) {
  auto bits = [](float x) {
    uint32_t b;
    std::memcpy(&b, &x, sizeof b);
    return static_cast<uint64_t>(b);
  };
  uint64_t h = mix64(static_cast<uint64_t>(unit.episode_seeds[i]) ^ kGoldenGamma);
  h = mix64(h ^ base_digests.at(static_cast<size_t>(unit.base_index[i])));
  h = mix64(h ^ static_cast<uint64_t>(unit.noise_key[i]));
  h = mix64(h ^ bits(unit.noise_scale[i]));
  if (unit.n_line > 0 && unit.partner_index[i] >= 0) {
    h = mix64(h ^ base_digests.at(static_cast<size_t>(unit.partner_index[i])));
    h = mix64(h ^ bits(unit.line_scale[i]));
    h = mix64(h ^ static_cast<uint64_t>(unit.iso_element[i]));
    h = mix64(h ^ static_cast<uint64_t>(unit.line_element[i]));
  }
  return h;
}

WorkResult::WorkResult(const qdwire::eval_batch_t& unit, const std::string& worker_id) {
  result_.utime = utime_now();
  result_.run_id = unit.run_id;
  result_.epoch = unit.epoch;
  result_.unit_id = unit.unit_id;
  result_.worker_id = worker_id;
  result_.status = qdwire::eval_result_t::STATUS_OK;
  result_.eval_seconds = 0;
  result_.n_steps = 0;
  result_.trajectory_chunks = 0;
  resize(0, 0);
}

void WorkResult::resize(int count, int descriptor_dim) {
  result_.count = count;
  result_.descriptor_dim = descriptor_dim;
  result_.n_descriptor_values = count * descriptor_dim;
  result_.fitness.assign(static_cast<size_t>(count), 0.0);
  result_.descriptors.assign(static_cast<size_t>(count) * descriptor_dim, 0.0);
  result_.valid.assign(static_cast<size_t>(count), false);
}

void WorkResult::fail(bool bad_unit, const std::string& error) {
  result_.status = bad_unit ? static_cast<int32_t>(qdwire::eval_result_t::STATUS_BAD_UNIT)
                            : static_cast<int32_t>(qdwire::eval_result_t::STATUS_TASK_ERROR);
  result_.error = error;
  resize(0, 0);
  result_.n_steps = 0;
  result_.steps.clear();
  result_.terminated.clear();
  result_.trajectory_chunks = 0;
}

int trajectory_chunk_rows(const TrajectoryShape& shape, int max_bytes) {
  // Header fields and the worker id: well under 256 bytes.
  const int row_bytes = 4 * shape.row_width();
  return std::max(1, (max_bytes - 256) / row_bytes);
}

int64_t trajectory_rows(const qdwire::eval_result_t& r) {
  int64_t rows = 0;
  for (int32_t s : r.steps)
    if (s > 0) rows += static_cast<int64_t>(s) + 1;
  return rows;
}

void set_steps(qdwire::eval_result_t& result, const std::vector<int32_t>& steps) {
  result.n_steps = static_cast<int32_t>(steps.size());
  result.steps = steps;
  result.terminated.assign(steps.size(), false);
}

std::vector<qdwire::trajectory_chunk_t> make_trajectory_chunks(
    qdwire::eval_result_t& result, const std::vector<int32_t>& steps,
    const std::vector<uint8_t>& terminated, const TrajectoryShape& shape,
    const std::vector<float>& rows, int rows_per_chunk) {
  result.n_steps = static_cast<int32_t>(steps.size());
  result.steps = steps;
  result.terminated.assign(terminated.begin(), terminated.end());
  const int width = shape.row_width();
  const int64_t total = static_cast<int64_t>(rows.size()) / width;
  std::vector<qdwire::trajectory_chunk_t> chunks;
  for (int64_t first = 0; first < total; first += rows_per_chunk) {
    qdwire::trajectory_chunk_t c;
    c.utime = utime_now();
    c.run_id = result.run_id;
    c.epoch = result.epoch;
    c.unit_id = result.unit_id;
    c.worker_id = result.worker_id;
    c.chunk = static_cast<int32_t>(chunks.size());
    c.obs_dim = shape.obs_dim;
    c.action_dim = shape.action_dim;
    c.state_dim = shape.state_dim;
    const int64_t n = std::min<int64_t>(rows_per_chunk, total - first);
    c.n_values = static_cast<int32_t>(n * width);
    c.values.assign(rows.begin() + first * width, rows.begin() + (first + n) * width);
    chunks.push_back(std::move(c));
  }
  result.trajectory_chunks = static_cast<int32_t>(chunks.size());
  return chunks;
}

bool steps_fit(const qdwire::eval_result_t& r, int max_steps) {
  if (r.n_steps != r.count || static_cast<int>(r.steps.size()) != r.count ||
      static_cast<int>(r.terminated.size()) != r.count)
    return false;
  for (int i = 0; i < r.count; ++i) {
    const int32_t s = r.steps[i];
    if (r.valid[i] ? (s < 1 || s > max_steps) : (s != 0 || r.terminated[i])) return false;
  }
  return true;
}

bool trajectories_fit(const qdwire::eval_result_t& r, int max_steps, int rows_per_chunk) {
  if (rows_per_chunk < 1 || !steps_fit(r, max_steps)) return false;
  const int64_t rows = trajectory_rows(r);
  return r.trajectory_chunks == (rows + rows_per_chunk - 1) / rows_per_chunk;
}

bool chunk_fits(const qdwire::trajectory_chunk_t& c, const TrajectoryShape& shape, int64_t rows,
                int rows_per_chunk) {
  if (chunk_shape(c) != shape || c.chunk < 0 || rows_per_chunk < 1)
    return false;
  const int64_t first = static_cast<int64_t>(c.chunk) * rows_per_chunk;
  if (first >= rows) return false;
  const int64_t n = std::min<int64_t>(rows_per_chunk, rows - first);
  if (c.n_values != n * shape.row_width() ||
      static_cast<int64_t>(c.values.size()) != c.n_values)
    return false;
  for (float v : c.values)
    if (!std::isfinite(v)) return false;
  return true;
}

bool result_fits(const qdwire::eval_result_t& r, int count, int descriptor_dim) {
  return r.count == count && r.descriptor_dim == descriptor_dim &&
         r.n_descriptor_values == static_cast<int64_t>(count) * descriptor_dim &&
         static_cast<int>(r.fitness.size()) == count && static_cast<int>(r.valid.size()) == count &&
         r.descriptors.size() == static_cast<size_t>(count) * descriptor_dim;
}

bool evaluation_finite(const qdwire::eval_result_t& r, int i) {
  const size_t d = static_cast<size_t>(r.descriptor_dim);
  if (!std::isfinite(r.fitness[i])) return false;
  for (size_t k = 0; k < d; ++k)
    if (!std::isfinite(r.descriptors[static_cast<size_t>(i) * d + k])) return false;
  return true;
}

bool valid_values_finite(const qdwire::eval_result_t& r) {
  for (int i = 0; i < static_cast<int>(r.fitness.size()); ++i)
    if (r.valid[i] && !evaluation_finite(r, i)) return false;
  return true;
}

}  // namespace qdfleet
