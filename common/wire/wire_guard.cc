#include "common/wire/wire_guard.h"

#include <map>
#include <sstream>
#include <vector>

namespace qdfleet {

const char* wire_layout(const std::string& type_name) {
  static const std::map<std::string, const char*> layouts = {
      {"eval_batch_t",
       "int64_t utime; int64_t run_id; int32_t epoch; int64_t unit_id; int64_t worker_seq; "
       "int64_t generation; int64_t first_index; int32_t task_config_size; "
       "byte task_config[task_config_size]; int32_t genotype_dim; int32_t n_bases; "
       "int32_t n_base_values; float bases[n_base_values]; int32_t n_parent_refs; "
       "int64_t parent_elite[n_parent_refs]; int64_t parent_digest[n_parent_refs]; int32_t count; "
       "int16_t base_index[count]; float noise_scale[count]; int64_t noise_key[count]; "
       "int64_t episode_seeds[count]; int32_t n_line; int16_t partner_index[n_line]; "
       "float line_scale[n_line]; int64_t iso_element[n_line]; int64_t line_element[n_line]; "
       "int32_t trajectory_chunk_rows; int32_t n_exploration; "
       "float exploration[n_exploration]; string reply_address;"},
      {"eval_result_t",
       "int64_t utime; int64_t run_id; int32_t epoch; int64_t unit_id; string worker_id; "
       "int32_t status; string error; int32_t count; int32_t descriptor_dim; "
       "double fitness[count]; int32_t n_descriptor_values; "
       "double descriptors[n_descriptor_values]; boolean valid[count]; double eval_seconds; "
       "int32_t n_steps; int32_t steps[n_steps]; boolean terminated[n_steps]; "
       "int32_t trajectory_chunks;"},
      {"trajectory_chunk_t",
       "int64_t utime; int64_t run_id; int32_t epoch; int64_t unit_id; string worker_id; "
       "int32_t chunk; int32_t obs_dim; int32_t action_dim; int32_t state_dim; int32_t n_values; "
       "float values[n_values];"},
      {"learner_chunk_t",
       "int64_t utime; int64_t run_id; int32_t epoch; int64_t generation; int8_t kind; "
       "int8_t learner; int64_t total; int64_t first; int32_t width; int32_t n_values; "
       "float values[n_values];"},
      {"variation_unit_t",
       "int64_t utime; int64_t run_id; int32_t epoch; int64_t unit_id; int64_t generation; "
       "int32_t task_config_size; byte task_config[task_config_size]; int32_t n_critic_hidden; "
       "int32_t critic_hidden[n_critic_hidden]; int32_t steps; double learning_rate; "
       "int32_t batch_size; int64_t buffer_added; int64_t buffer_capacity; "
       "int32_t genotype_dim; int32_t count; int8_t learner[count]; int64_t key[count]; "
       "int32_t n_parent_values; float parents[n_parent_values]; string reply_address;"},
      {"variation_result_t",
       "int64_t utime; int64_t run_id; int32_t epoch; int64_t unit_id; string worker_id; "
       "int32_t status; string error; int32_t genotype_dim; int32_t count; "
       "int32_t n_child_values; float children[n_child_values]; int32_t n_missing; "
       "int64_t missing_first[n_missing]; int64_t missing_count[n_missing]; "
       "int32_t n_missing_critics; int8_t missing_critics[n_missing_critics]; double seconds;"},
      {"agent_blob_t",
       "int64_t utime; int64_t run_id; int32_t epoch; int8_t kind; string digest; int64_t total; "
       "int64_t offset; int32_t n_bytes; byte bytes[n_bytes];"},
      {"train_unit_t",
       "int64_t utime; int64_t run_id; int32_t epoch; int64_t unit_id; int64_t generation; "
       "int32_t agent; int8_t kind; int32_t obs_dim; int32_t action_dim; int32_t state_dim; "
       "int32_t n_policy_hidden; int32_t policy_hidden[n_policy_hidden]; "
       "int32_t n_critic_hidden; int32_t critic_hidden[n_critic_hidden]; int32_t batch_size; "
       "double tau; int64_t buffer_capacity; int32_t n_hyperparameters; "
       "double hyperparameters[n_hyperparameters]; int32_t steps; int64_t key; "
       "string learner_digest; string buffer_id; string base_id; string buffer_blob; "
       "int32_t piece_bytes; string reply_address;"},
      {"train_result_t",
       "int64_t utime; int64_t run_id; int32_t epoch; int64_t unit_id; string worker_id; "
       "int32_t status; string error; string learner_digest; int64_t total; int64_t offset; "
       "int32_t n_bytes; byte bytes[n_bytes]; int32_t n_missing; string missing[n_missing]; "
       "double seconds;"},
      {"master_status_t",
       "int64_t utime; int64_t run_id; int32_t epoch; string experiment; int64_t generation; "
       "int64_t evaluations; int64_t max_evaluations; double eval_per_s; "
       "double work_bytes_per_eval; double result_bytes_per_eval; double coverage; "
       "double qd_score; double max_fitness; int32_t workers_alive; int32_t units_in_flight; "
       "int32_t units_queued; int64_t units_reissued; int64_t results_duplicate; "
       "int64_t units_quarantined; int64_t messages_rejected; int32_t n_reject_reasons; "
       "string reject_reasons[n_reject_reasons]; int64_t reject_counts[n_reject_reasons]; "
       "boolean done; int8_t state; int32_t n_warnings; string warnings[n_warnings];"},
      {"work_request_t",
       "int64_t utime; string worker_id; int64_t run_id; int32_t epoch; int32_t free_slots; "
       "int64_t last_seq_received; string own_address; int32_t n_missing; "
       "int64_t missing_parents[n_missing];"},
      {"parent_genotypes_t",
       "int64_t utime; int64_t run_id; int32_t epoch; int32_t genotype_dim; int32_t count; "
       "int64_t elite[count]; int32_t n_values; float values[n_values]; int32_t n_recipes; "
       "int64_t recipe_elite[n_recipes]; int64_t recipe_digest[n_recipes]; int64_t recipe_parent1[n_recipes]; "
       "int64_t recipe_parent2[n_recipes]; float recipe_iso_sigma[n_recipes]; float recipe_line_sigma[n_recipes]; "
       "int64_t recipe_key[n_recipes]; int64_t recipe_iso_element[n_recipes]; int64_t recipe_line_element[n_recipes]; "
       "int32_t n_retired; int64_t retired[n_retired]; int32_t n_unknown; int64_t unknown[n_unknown];"},
      {"worker_heartbeat_t",
       "int64_t utime; string worker_id; string host; int32_t pid; int32_t threads; "
       "int64_t run_id; int32_t epoch; int32_t free_slots; int64_t last_seq_received; "
       "string own_address; int64_t replies_sent; "
       "int64_t units_received; "
       "int64_t units_done; int64_t evaluations_done; int64_t units_rejected; "
       "double busy_seconds; int32_t n_warnings; string warnings[n_warnings]; int32_t n_tasks; "
       "string tasks[n_tasks];"},
  };
  const auto it = layouts.find(type_name);
  return it == layouts.end() ? nullptr : it->second;
}

namespace {

struct Field {
  std::string type, name, dim;  // dim empty for scalars
};

std::vector<Field> parse_layout(const char* layout) {
  std::vector<Field> fields;
  std::stringstream ss(layout);
  std::string decl;
  while (std::getline(ss, decl, ';')) {
    std::stringstream ds(decl);
    Field f;
    if (!(ds >> f.type >> f.name)) continue;
    if (const auto b = f.name.find('['); b != std::string::npos) {
      f.dim = f.name.substr(b + 1, f.name.size() - b - 2);
      f.name = f.name.substr(0, b);
    }
    fields.push_back(f);
  }
  return fields;
}

int fixed_size(const std::string& type) {
  if (type == "int8_t" || type == "byte" || type == "boolean") return 1;
  if (type == "int16_t") return 2;
  if (type == "int32_t" || type == "float") return 4;
  if (type == "int64_t" || type == "double") return 8;
  return 0;  // string
}

int64_t read_int(const uint8_t* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | p[i];
  // Sign-extend from the field's width.
  const int shift = 64 - 8 * bytes;
  return static_cast<int64_t>(v << shift) >> shift;
}

}  // namespace

bool wire_fits(const char* layout, const uint8_t* data, size_t size) {
  if (layout == nullptr || size < 8) return false;
  static thread_local std::map<const char*, std::vector<Field>> cache;
  auto it = cache.find(layout);
  if (it == cache.end()) it = cache.emplace(layout, parse_layout(layout)).first;
  size_t pos = 8;  // fingerprint
  std::map<std::string, int64_t> dims;
  for (const Field& f : it->second) {
    int64_t n = 1;
    if (!f.dim.empty()) {
      const auto d = dims.find(f.dim);
      if (d == dims.end() || d->second < 0) return false;
      n = d->second;
    }
    const int width = fixed_size(f.type);
    for (int64_t k = 0; k < n; ++k) {
      if (width == 0) {  // string: int32 length including the NUL, then the bytes
        if (size - pos < 4) return false;
        const int64_t len = read_int(data + pos, 4);
        pos += 4;
        if (len < 1 || static_cast<uint64_t>(len) > size - pos) return false;
        pos += static_cast<size_t>(len);
        continue;
      }
      if (f.dim.empty() && (f.type == "int32_t" || f.type == "int64_t" || f.type == "int16_t" ||
                            f.type == "int8_t" || f.type == "byte")) {
        if (size - pos < static_cast<size_t>(width)) return false;
        dims[f.name] = read_int(data + pos, width);
        pos += static_cast<size_t>(width);
        continue;
      }
      // Fixed-width elements: check the whole run at once.
      const uint64_t bytes = static_cast<uint64_t>(n - k) * static_cast<uint64_t>(width);
      if (bytes > size - pos) return false;
      pos += static_cast<size_t>(bytes);
      break;
    }
  }
  return pos == size;
}

}  // namespace qdfleet
