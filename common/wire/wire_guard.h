// A bounds check that runs before LCM's generated decoder. The generated C++ resizes each
// array to its declared length before it looks at how many bytes are left, so a 100-byte
// message declaring 2^31 doubles would make it allocate 16 GiB. wire_fits() walks the
// encoding with the field layout of the type and accepts the message only if every declared
// length is non-negative and every field fits exactly into `size` bytes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace qdfleet {

// The field declarations of each wire type, in order, read from proto/lcm/*.lcm at build
// time (proto/lcm_layouts.cmake; tests/wire/wire_guard_test.cc reads the files its own way).
const char* wire_layout(const std::string& type_name);

// True when `data` (fingerprint included) is a complete encoding of a message with the
// given layout and nothing else.
bool wire_fits(const char* layout, const uint8_t* data, size_t size);

}  // namespace qdfleet
