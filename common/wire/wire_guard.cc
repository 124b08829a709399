#include "common/wire/wire_guard.h"

#include <map>
#include <sstream>
#include <vector>

namespace qdfleet {

const char* wire_layout(const std::string& type_name) {
  static const std::map<std::string, const char*> layouts = {
#include "qdwire/wire_layouts.inc"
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
