#include "master/emitters/registry.h"

#include <stdexcept>

#include "common/config_error.h"
#include "master/emitters/cma_me.h"
#include "master/emitters/es_family.h"
#include "master/emitters/map_elites.h"
#include "master/emitters/me_es.h"
#include "master/emitters/me_sampling.h"
#include "master/emitters/memes.h"
#include "master/emitters/pbt_me.h"
#include "master/emitters/pga_me.h"
#include "master/emitters/qd_pg.h"
#include "master/emitters/random_search.h"

namespace qdfleet {

namespace pb = google::protobuf;

EmitterRegistry::EmitterRegistry() {
  add(emitter_row<MapElitesEmitter>("map_elites"));
  add(emitter_row<MeSamplingEmitter>("me_sampling"));
  add(emitter_row<EsFamilyEmitter>("es"));
  add(emitter_row<MeEsEmitter>("me_es"));
  add(emitter_row<MemesEmitter>("memes"));
  add(emitter_row<PgaMeEmitter>("pga_me"));
  add(emitter_row<QdPgEmitter>("qd_pg"));
  add(emitter_row<PbtMeEmitter>("pbt_me"));
  add(emitter_row<PbtEmitter>("pbt"));
  add(emitter_row<CmaMeEmitter>("cma_me"));
  add(emitter_row<RandomSearchEmitter>("random_search"));
}

EmitterRegistry& EmitterRegistry::instance() {
  static EmitterRegistry registry;
  return registry;
}

const pb::FieldDescriptor* emitter_oneof_field(const std::string& name) {
  const pb::FieldDescriptor* f = config::EmitterConfig::descriptor()->FindFieldByName(name);
  if (f == nullptr || f->containing_oneof() == nullptr)
    throw std::invalid_argument("EmitterConfig has no oneof member '" + name + "'");
  return f;
}

void EmitterRegistry::add(EmitterRow row) {
  if (row.field == nullptr || row.field->containing_type() != config::EmitterConfig::descriptor() ||
      row.field->cpp_type() != pb::FieldDescriptor::CPPTYPE_MESSAGE || row.field->is_repeated())
    throw std::invalid_argument("emitter row: not a message field of EmitterConfig");
  if (row.validate == nullptr || row.make == nullptr)
    throw std::invalid_argument("emitter row " + row.field->full_name() + ": no validate or make");
  for (const EmitterRow& r : rows_)
    if (r.field == row.field)
      throw std::invalid_argument("emitter row " + row.field->full_name() + " added twice");
  rows_.push_back(row);
}

EmitterChoice EmitterRegistry::choose(const config::EmitterConfig& config) const {
  std::vector<const pb::FieldDescriptor*> set;
  config.GetReflection()->ListFields(config, &set);
  std::string known;
  for (const EmitterRow& r : rows_)
    known += (known.empty() ? "" : ", ") +
             (r.field->is_extension() ? "[" + r.field->full_name() + "]" : r.field->name());
  if (set.empty())
    throw ConfigError("config: 'emitter' names no algorithm (one of: " + known +
                      "; e.g. emitter { map_elites { batch_size: 1024 } })");
  if (set.size() > 1)
    throw ConfigError("config: 'emitter' names more than one algorithm (one of: " + known + ")");
  const pb::FieldDescriptor* field = set.front();
  for (const EmitterRow& r : rows_) {
    if (r.field != field) continue;
    EmitterChoice choice;
    choice.row = &r;
    choice.settings = &config.GetReflection()->GetMessage(config, field);
    choice.where = "emitter." + (field->is_extension() ? "[" + field->full_name() + "]" : field->name());
    return choice;
  }
  throw ConfigError("config: emitter '" + field->full_name() + "' is not available in this program (" +
                    known + ")");
}

EmitterChoice validate_emitter(const config::EmitterConfig& config) {
  EmitterChoice choice = EmitterRegistry::instance().choose(config);
  choice.row->validate(*choice.settings, choice.where);
  return choice;
}

std::unique_ptr<Emitter> make_emitter(const config::EmitterConfig& config, const TaskSpec& spec,
                                      uint64_t seed) {
  const EmitterChoice choice = validate_emitter(config);
  return choice.row->make(*choice.settings, spec, seed);
}

EmitterFootprint emitter_footprint(const config::EmitterConfig& config, const TaskSpec& spec) {
  const EmitterChoice choice = validate_emitter(config);
  return choice.row->footprint(*choice.settings, spec);
}

}  // namespace qdfleet
