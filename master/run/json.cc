#include "master/run/json.h"

#include <cmath>
#include <cstdio>

namespace qdfleet {

std::string json_number(double x) {
  if (!std::isfinite(x)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

std::string json_counts(const std::map<std::string, uint64_t>& counts) {
  std::string out = "{";
  for (const auto& [name, n] : counts)
    out += (out.size() > 1 ? ",\"" : "\"") + name + "\":" + std::to_string(n);
  return out + "}";
}

}  // namespace qdfleet
