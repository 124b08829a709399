// The pieces of the one-line JSON summaries the master-side programs print.
#pragma once

#include <cstdint>
#include <map>
#include <string>

namespace qdfleet {

// A JSON number with 10 significant digits; null for NaN and infinities.
std::string json_number(double x);

// A JSON string: quoted, with quotes, backslashes and control characters escaped.
std::string json_string(const std::string& text);

// {"name":count,...} of a map of counters, names escaped as JSON strings.
std::string json_counts(const std::map<std::string, uint64_t>& counts);

}  // namespace qdfleet
