// Loading and validating experiment configs (protobuf text format).
#pragma once

#include <string>
#include <vector>

#include "proto/config.pb.h"

namespace qdfleet {

// Parses a text-format ExperimentConfig from `path`. Throws ConfigError with
// "path:line:column: message" on a syntax error or unknown field, or when the file
// cannot be read.
config::ExperimentConfig load_config(const std::string& path);

// Parses `text` (a config or a fragment of one); `origin` names it in error messages.
config::ExperimentConfig parse_config_text(const std::string& text, const std::string& origin);

// Overlays every field set in `fragment` onto `target`: scalars are replaced, messages
// are merged recursively, repeated fields are replaced whole (so
// --set 'archive { grid { shape: [50, 50] } }' gives a 50x50 grid, not four entries), and
// setting one member of a oneof clears the others.
void overlay_config(const config::ExperimentConfig& fragment, config::ExperimentConfig& target);

// The --set fragments, in order, as one overlay (for overlay_config); each named "--set #N"
// in error messages.
config::ExperimentConfig set_fragments(const std::vector<std::string>& fragments);

// Checks everything that does not need the task spec: emitter present, budget set, sane
// scheduler values, and so on. Throws ConfigError naming the field.
void validate_config(const config::ExperimentConfig& config);

// Whether work units name their MAP-Elites parents (scheduler.parent_references) when the
// workers are `networked` (udpm; not qd-run's, which share the master's process): as the
// config sets it, else for genotypes of kParentReferencesMinGenes floats or more over a
// network, where a parent whole costs a hundred times its reference and a network's loss
// costs little against the episodes (README "MAP-Elites children on the wire").
constexpr int kParentReferencesMinGenes = 1024;
bool parent_references_on(const config::SchedulerConfig& scheduler, int genotype_dim, bool networked);

// The config with every default made explicit, as text (for logs and --print-config).
std::string config_to_text(const config::ExperimentConfig& config);

}  // namespace qdfleet
