// The algorithms the master runs, one row each. A row ties the field of EmitterConfig that
// selects an algorithm (a member of its `kind` oneof, or an extension of EmitterConfig for
// an algorithm defined outside proto/config.proto) to how its settings are checked, how it
// is built, and what it supports. Nothing outside the algorithm's own files and its row
// names an algorithm: the config check, the factory and the asynchronous-mode rule all
// read this table.
//
// Adding an algorithm `foo` (README "Adding an algorithm" shows one):
//   1. proto/emitters/foo.proto: `message Foo { ... }` (package qdfleet.config, defaults in
//      the fields) with the line `// EmitterConfig.kind: Foo foo = N;` before it;
//   2. master/emitters/foo.{h,cc}: `class FooEmitter final : public Emitter` with
//        using Config = config::Foo;
//        static constexpr bool kAsynchronous = ...;  // may take a generation in parts
//        static void validate(const Config&, const std::string& where);  // ConfigError
//        static EmitterFootprint footprint(const Config&, const TaskSpec&);  // memory check
//        FooEmitter(const Config&, const TaskSpec&, uint64_t seed);
//      and do_ask / do_tell (emitter.h), save_state / load_state if it has state, and the
//      interfaces of emitter_capabilities.h it needs;
//   3. one row in registry.cc: add(emitter_row<FooEmitter>("foo"));
//   4. tests/emitters/foo_test.cc, with its resume check (expect_resumes_exactly).
#pragma once

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/tasks/task_spec.h"
#include "master/emitters/emitter.h"
#include "proto/config.pb.h"

namespace qdfleet {

struct EmitterRow {
  const google::protobuf::FieldDescriptor* field = nullptr;  // of config::EmitterConfig
  bool asynchronous = false;  // may run with scheduler { mode: ASYNCHRONOUS }
  // Checks the settings; `where` names them in messages ("emitter.memes"). Throws ConfigError.
  void (*validate)(const google::protobuf::Message& settings, const std::string& where) = nullptr;
  std::unique_ptr<Emitter> (*make)(const google::protobuf::Message& settings, const TaskSpec& spec,
                                   uint64_t seed) = nullptr;
  EmitterFootprint (*footprint)(const google::protobuf::Message& settings, const TaskSpec& spec) = nullptr;
};

// The row of emitter class E for `field`, whose message type must be E::Config.
template <class E>
EmitterRow emitter_row(const google::protobuf::FieldDescriptor* field) {
  using Config = typename E::Config;
  EmitterRow row;
  row.field = field;
  row.asynchronous = E::kAsynchronous;
  row.validate = [](const google::protobuf::Message& m, const std::string& where) {
    E::validate(dynamic_cast<const Config&>(m), where);
  };
  row.make = [](const google::protobuf::Message& m, const TaskSpec& spec,
                uint64_t seed) -> std::unique_ptr<Emitter> {
    return std::make_unique<E>(dynamic_cast<const Config&>(m), spec, seed);
  };
  row.footprint = [](const google::protobuf::Message& m, const TaskSpec& spec) {
    return E::footprint(dynamic_cast<const Config&>(m), spec);
  };
  return row;
}

// The member `name` of EmitterConfig's `kind` oneof. Throws std::invalid_argument when
// there is none.
const google::protobuf::FieldDescriptor* emitter_oneof_field(const std::string& name);

template <class E>
EmitterRow emitter_row(const std::string& oneof_member) {
  return emitter_row<E>(emitter_oneof_field(oneof_member));
}

// The algorithm an EmitterConfig selects: its row, its settings and their name.
struct EmitterChoice {
  const EmitterRow* row = nullptr;
  const google::protobuf::Message* settings = nullptr;  // points into the EmitterConfig
  std::string where;                                    // "emitter.memes"
};

class EmitterRegistry {
 public:
  // The registry of the built-in algorithms (and of whatever add() was given).
  static EmitterRegistry& instance();

  // Adds an algorithm; for one configured through an extension of EmitterConfig. Not
  // thread-safe: call before any experiment is built. Throws std::invalid_argument when the
  // field is not a message field of EmitterConfig, lacks validate or make, or has a row.
  void add(EmitterRow row);

  // The one algorithm `config` sets. Throws ConfigError when it sets none, several, or one
  // without a row.
  EmitterChoice choose(const config::EmitterConfig& config) const;

  const std::vector<EmitterRow>& rows() const { return rows_; }

 private:
  EmitterRegistry();
  std::vector<EmitterRow> rows_;
};

// choose() then the row's validate. Throws ConfigError.
EmitterChoice validate_emitter(const config::EmitterConfig& config);
// validate_emitter() then the row's make. Throws ConfigError.
std::unique_ptr<Emitter> make_emitter(const config::EmitterConfig& config, const TaskSpec& spec,
                                      uint64_t seed);
// validate_emitter() then the row's footprint. Throws ConfigError.
EmitterFootprint emitter_footprint(const config::EmitterConfig& config, const TaskSpec& spec);

}  // namespace qdfleet
