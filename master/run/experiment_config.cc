#include "master/run/experiment_config.h"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "common/config_error.h"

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

void require(bool ok, const std::string& message) {
  if (!ok) throw ConfigError(message);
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

namespace {

void validate_map_elites(const config::MapElites& me, const std::string& where) {
  require(me.batch_size() >= 1 && me.batch_size() <= 10000000,
          "config: " + where + ".batch_size must be in [1, 1e7]");
  require(me.initial_population() <= 10000000,
          "config: " + where + ".initial_population must be <= 1e7");
  require(me.isoline().iso_sigma() >= 0 && std::isfinite(me.isoline().iso_sigma()),
          "config: " + where + ".isoline.iso_sigma must be finite and >= 0");
  require(me.isoline().line_sigma() >= 0 && std::isfinite(me.isoline().line_sigma()),
          "config: " + where + ".isoline.line_sigma must be finite and >= 0");
}

void validate_es(const config::EsParameters& es, const std::string& where) {
  if (es.has_population())
    require(es.population() >= 2 && es.population() % 2 == 0 && es.population() <= 1000000,
            "config: " + where + ".population must be even and in [2, 1e6] (mirrored pairs)");
  require(es.sigma() > 0 && std::isfinite(es.sigma()), "config: " + where + ".sigma must be > 0");
  require(es.learning_rate() > 0 && std::isfinite(es.learning_rate()),
          "config: " + where + ".learning_rate must be > 0");
  require(es.l2_coefficient() >= 0 && std::isfinite(es.l2_coefficient()),
          "config: " + where + ".l2_coefficient must be >= 0");
}

void validate_novelty(const config::NoveltyConfig& n, const std::string& where) {
  require(n.k() >= 1 && n.k() <= 10000, "config: " + where + ".k must be in [1, 10000]");
  require(n.fifo_size() >= 1 && n.fifo_size() <= 10000000,
          "config: " + where + ".fifo_size must be in [1, 1e7]");
}

void validate_emitter(const config::EmitterConfig& e) {
  if (e.has_map_elites()) validate_map_elites(e.map_elites(), "emitter.map_elites");
  if (e.has_es()) {
    const auto& f = e.es();
    validate_es(f.es(), "emitter.es.es");
    validate_novelty(f.novelty(), "emitter.es.novelty");
    require(f.meta_population() <= 1000, "config: emitter.es.meta_population must be <= 1000");
    require(!f.has_fitness_weight() || (f.fitness_weight() >= 0 && f.fitness_weight() <= 1),
            "config: emitter.es.fitness_weight must be in [0, 1]");
    require(f.weight_step() >= 0 && f.weight_step() <= 1,
            "config: emitter.es.weight_step must be in [0, 1]");
    require(f.stagnation_generations() >= 1, "config: emitter.es.stagnation_generations must be >= 1");
  }
  if (e.has_me_es()) {
    validate_es(e.me_es().es(), "emitter.me_es.es");
    validate_novelty(e.me_es().novelty(), "emitter.me_es.novelty");
    require(e.me_es().switch_every() >= 1, "config: emitter.me_es.switch_every must be >= 1");
  }
  if (e.has_memes()) {
    const auto& m = e.memes();
    validate_es(m.es(), "emitter.memes.es");
    validate_novelty(m.novelty(), "emitter.memes.novelty");
    require(m.emitters() >= 1 && m.emitters() <= 4096, "config: emitter.memes.emitters must be in [1, 4096]");
    require(m.explore_proportion() >= 0 && m.explore_proportion() <= 1,
            "config: emitter.memes.explore_proportion must be in [0, 1]");
    const uint64_t pop = m.es().has_population() ? m.es().population() : 512;
    require(m.emitters() * (pop + 1) <= 10000000,
            "config: emitter.memes: emitters * (population + 1) must be <= 1e7 evaluations a generation");
  }
  if (e.has_me_sampling()) {
    validate_map_elites(e.me_sampling().map_elites(), "emitter.me_sampling.map_elites");
    const uint64_t s = e.me_sampling().samples();
    require(s >= 1 && s <= 100000, "config: emitter.me_sampling.samples must be in [1, 1e5]");
    require(s * e.me_sampling().map_elites().batch_size() <= 10000000,
            "config: emitter.me_sampling: samples * batch_size must be <= 1e7 evaluations a generation");
  }
}

}  // namespace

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
    require(cvt.cells() >= 1, "config: archive.cvt.cells must be >= 1");
    require(cvt.samples() >= cvt.cells(),
            "config: archive.cvt.samples (" + std::to_string(cvt.samples()) +
                ") must be >= archive.cvt.cells (" + std::to_string(cvt.cells()) + ")");
    require(cvt.max_iterations() >= 1, "config: archive.cvt.max_iterations must be >= 1");
  }
  require(c.has_emitter() && c.emitter().kind_case() != config::EmitterConfig::KIND_NOT_SET,
          "config: 'emitter' is missing (e.g. emitter { map_elites { batch_size: 1024 } })");
  validate_emitter(c.emitter());
  require(c.scheduler().mode() == config::SchedulerConfig::SYNCHRONOUS || c.emitter().has_map_elites(),
          "config: scheduler.mode ASYNCHRONOUS needs emitter.map_elites (the ES-based emitters and "
          "ME-Sampling need each generation whole)");
  require(c.budget().max_evaluations() > 0 || c.budget().max_generations() > 0,
          "config: set budget.max_evaluations or budget.max_generations");
  const auto& s = c.scheduler();
  require(s.max_unit_bytes() >= 1024, "config: scheduler.max_unit_bytes must be >= 1024");
  require(s.lease_floor_s() > 0 && std::isfinite(s.lease_floor_s()),
          "config: scheduler.lease_floor_s must be > 0");
  require(s.lease_factor() >= 1 && std::isfinite(s.lease_factor()),
          "config: scheduler.lease_factor must be >= 1");
  require(s.worker_timeout_s() > 0 && std::isfinite(s.worker_timeout_s()),
          "config: scheduler.worker_timeout_s must be > 0");
  require(s.max_attempts() >= 1, "config: scheduler.max_attempts must be >= 1");
  require(c.output().progress_period_s() > 0, "config: output.progress_period_s must be > 0");
  require(c.output().status_period_s() > 0, "config: output.status_period_s must be > 0");
  require(!c.channel_prefix().empty() &&
              c.channel_prefix().find_first_of(" \t\n*?[]().") == std::string::npos,
          "config: channel_prefix must be non-empty without spaces or regex characters");
}

std::string config_to_text(const config::ExperimentConfig& config) {
  std::string out;
  pb::TextFormat::PrintToString(config, &out);
  return out;
}

}  // namespace qdfleet
