// The message of the ConfigError a call throws, for tests of what a refusal says.
#pragma once

#include <string>

#include "common/config_error.h"

namespace qdfleet {

// The message of the ConfigError `f` throws ("" when it throws none).
template <class F>
std::string config_error(F f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace qdfleet
