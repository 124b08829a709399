#include "master/run/experiment_config.h"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "common/config_error.h"
#include "master/emitters/registry.h"

namespace qdfleet {

namespace pb = google::protobuf;

namespace {

// Collects the first parser error with its position, instead of protobuf's stderr log.
class ErrorCollector : public pb::io::ErrorCollector {
 public:
  explicit ErrorCollector(std::string origin) : origin_(std::move(origin)) {}
  void AddError(int line, pb::io::ColumnNumber column, const std::string& message) override {
    if (first_.empty())
      first_ = origin_ + ":" + std::to_string(line + 1) + ":" + std::to_string(column + 1) +
               ": " + message;
  }
  void AddWarning(int, pb::io::ColumnNumber, const std::string&) override {}
  const std::string& first() const { return first_; }

 private:
  std::string origin_;
  std::string first_;
};

void overlay_message(const pb::Message& from, pb::Message& to) {
  const pb::Reflection* rf = from.GetReflection();
  const pb::Reflection* rt = to.GetReflection();
  std::vector<const pb::FieldDescriptor*> fields;
  rf->ListFields(from, &fields);
  for (const pb::FieldDescriptor* f : fields) {
    if (f->is_repeated()) {
      rt->ClearField(&to, f);
      const int n = rf->FieldSize(from, f);
      for (int i = 0; i < n; ++i) {
        switch (f->cpp_type()) {
#define QD_COPY_REPEATED(TYPE, NAME) \
  case pb::FieldDescriptor::CPPTYPE_##TYPE: rt->Add##NAME(&to, f, rf->GetRepeated##NAME(from, f, i)); break;
          QD_COPY_REPEATED(INT32, Int32)
          QD_COPY_REPEATED(INT64, Int64)
          QD_COPY_REPEATED(UINT32, UInt32)
          QD_COPY_REPEATED(UINT64, UInt64)
          QD_COPY_REPEATED(DOUBLE, Double)
          QD_COPY_REPEATED(FLOAT, Float)
          QD_COPY_REPEATED(BOOL, Bool)
          QD_COPY_REPEATED(STRING, String)
          QD_COPY_REPEATED(ENUM, Enum)
#undef QD_COPY_REPEATED
          case pb::FieldDescriptor::CPPTYPE_MESSAGE:
            rt->AddMessage(&to, f)->CopyFrom(rf->GetRepeatedMessage(from, f, i));
            break;
        }
      }
      continue;
    }
    switch (f->cpp_type()) {
#define QD_COPY(TYPE, NAME) \
  case pb::FieldDescriptor::CPPTYPE_##TYPE: rt->Set##NAME(&to, f, rf->Get##NAME(from, f)); break;
      QD_COPY(INT32, Int32)
      QD_COPY(INT64, Int64)
      QD_COPY(UINT32, UInt32)
      QD_COPY(UINT64, UInt64)
      QD_COPY(DOUBLE, Double)
      QD_COPY(FLOAT, Float)
      QD_COPY(BOOL, Bool)
      QD_COPY(STRING, String)
      QD_COPY(ENUM, Enum)
#undef QD_COPY
      case pb::FieldDescriptor::CPPTYPE_MESSAGE:
        // MutableMessage on a oneof member clears the oneof's other members.
        overlay_message(rf->GetMessage(from, f), *rt->MutableMessage(&to, f));
        break;
    }
  }
}

}  // namespace

config::ExperimentConfig parse_config_text(const std::string& text, const std::string& origin) {
  config::ExperimentConfig cfg;
  ErrorCollector errors(origin);
  pb::TextFormat::Parser parser;
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(text, &cfg))
    throw ConfigError(errors.first().empty() ? origin + ": cannot parse config" : errors.first());
  return cfg;
}

config::ExperimentConfig load_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open config file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_config_text(ss.str(), path);
}

void overlay_config(const config::ExperimentConfig& fragment, config::ExperimentConfig& target) {
  overlay_message(fragment, target);
}

config::ExperimentConfig set_fragments(const std::vector<std::string>& fragments) {
  config::ExperimentConfig overlay;
  int index = 0;
  for (const std::string& fragment : fragments)
    overlay_config(parse_config_text(fragment, "--set #" + std::to_string(++index)), overlay);
  return overlay;
}

void validate_config(const config::ExperimentConfig& c) {
  require(c.has_task(), "config: 'task' is missing (e.g. task { name: \"arm\" })");
  require(c.has_archive() && c.archive().kind_case() != config::ArchiveConfig::KIND_NOT_SET,
          "config: 'archive' needs 'grid { shape: ... }' or 'cvt { ... }'");
  if (c.archive().has_grid()) {
    require(c.archive().grid().shape_size() > 0, "config: archive.grid.shape is empty");
    for (uint32_t n : c.archive().grid().shape())
      require(n > 0, "config: archive.grid.shape entries must be >= 1");
  }
  if (c.archive().has_cvt()) {
    const auto& cvt = c.archive().cvt();
    require(cvt.cells() >= 1 && cvt.cells() <= 2147483647u, "config: archive.cvt.cells must be in [1, 2^31 - 1]");
    require(cvt.samples() <= 2147483647u, "config: archive.cvt.samples must be <= 2^31 - 1");
    require(cvt.samples() >= cvt.cells(),
            "config: archive.cvt.samples (" + std::to_string(cvt.samples()) +
                ") must be >= archive.cvt.cells (" + std::to_string(cvt.cells()) + ")");
    require(cvt.max_iterations() >= 1, "config: archive.cvt.max_iterations must be >= 1");
  }
  require(c.has_emitter(), "config: 'emitter' is missing (e.g. emitter { map_elites { batch_size: 1024 } })");
  const EmitterChoice emitter = validate_emitter(c.emitter());
  require(c.scheduler().mode() == config::SchedulerConfig::SYNCHRONOUS || emitter.row->asynchronous,
          "config: scheduler.mode ASYNCHRONOUS: " + emitter.where +
              " needs each generation whole (run it SYNCHRONOUS)");
  require(c.budget().max_evaluations() > 0 || c.budget().max_generations() > 0 ||
              c.budget().max_environment_steps() > 0,
          "config: set budget.max_evaluations, budget.max_generations or budget.max_environment_steps");
  const auto& s = c.scheduler();
  require(s.max_unit_bytes() >= 1024, "config: scheduler.max_unit_bytes must be >= 1024");
  require(s.lease_floor_s() > 0 && std::isfinite(s.lease_floor_s()),
          "config: scheduler.lease_floor_s must be > 0");
  require(s.lease_factor() >= 1 && std::isfinite(s.lease_factor()),
          "config: scheduler.lease_factor must be >= 1");
  require(s.worker_timeout_s() > 0 && std::isfinite(s.worker_timeout_s()),
          "config: scheduler.worker_timeout_s must be > 0");
  require(s.max_attempts() >= 1, "config: scheduler.max_attempts must be >= 1");
  require(s.backup_floor_s() > 0 && std::isfinite(s.backup_floor_s()),
          "config: scheduler.backup_floor_s must be > 0");
  require(s.backup_factor() >= 1 && std::isfinite(s.backup_factor()),
          "config: scheduler.backup_factor must be >= 1");
  require(!s.policy_gradients_on_workers() || c.emitter().has_pga_me() || c.emitter().has_qd_pg(),
          "config: scheduler.policy_gradients_on_workers: " + emitter.where +
              " has no policy-gradient children (it is for pga_me and qd_pg)");
  require(!s.agents_on_workers() || c.emitter().has_pbt_me() || c.emitter().has_pbt(),
          "config: scheduler.agents_on_workers: " + emitter.where + " trains no agents (it is for pbt_me and pbt)");
  require(c.output().progress_period_s() > 0, "config: output.progress_period_s must be > 0");
  require(c.output().status_period_s() > 0, "config: output.status_period_s must be > 0");
  require(!c.channel_prefix().empty() &&
              c.channel_prefix().find_first_of(" \t\n*?[]().") == std::string::npos,
          "config: channel_prefix must be non-empty without spaces or regex characters");
}

bool parent_references_on(const config::SchedulerConfig& scheduler, int genotype_dim, bool networked) {
  if (scheduler.has_parent_references()) return scheduler.parent_references();
  return networked && genotype_dim >= kParentReferencesMinGenes;
}

std::string config_to_text(const config::ExperimentConfig& config) {
  std::string out;
  pb::TextFormat::PrintToString(config, &out);
  return out;
}

}  // namespace qdfleet
