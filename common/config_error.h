// The one exception type for bad user input (config files, --set, CLI flags, checkpoints).
// The CLI maps it to exit code 2.
#pragma once

#include <stdexcept>
#include <string>

namespace qdfleet {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws ConfigError(message) unless `ok`: one line per validation rule.
inline void require(bool ok, const std::string& message) {
  if (!ok) throw ConfigError(message);
}

}  // namespace qdfleet
