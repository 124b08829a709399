#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "common/rng.h"
#include "common/wire/transport.h"
#include "common/wire/wire_guard.h"
#include "qdwire/eval_batch_t.hpp"
#include "qdwire/eval_result_t.hpp"
#include "qdwire/master_status_t.hpp"
#include "qdwire/work_request_t.hpp"
#include "qdwire/worker_heartbeat_t.hpp"

namespace qdfleet {
namespace {

// The field declarations of proto/lcm/NAME.lcm, normalised like wire_layout().
std::string layout_from_lcm_file(const std::string& name) {
  std::ifstream in(std::string(QD_SOURCE_DIR) + "/proto/lcm/" + name + ".lcm");
  std::string line, out;
  const std::regex field(R"(^\s*(int8_t|int16_t|int32_t|int64_t|float|double|byte|boolean|string)\s+(\w+(\[\w+\])?)\s*;)");
  while (std::getline(in, line)) {
    std::smatch m;
    if (std::regex_search(line, m, field)) out += (out.empty() ? "" : " ") + m[1].str() + " " + m[2].str() + ";";
  }
  return out;
}

// Every type of proto/lcm/ has its layout, as this reading of the file finds it (the build
// reads them with proto/lcm_layouts.cmake).
TEST(WireGuard, LayoutsMatchTheLcmFiles) {
  int types = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(QD_SOURCE_DIR) + "/proto/lcm")) {
    if (entry.path().extension() != ".lcm") continue;
    const std::string name = entry.path().stem().string();
    ASSERT_NE(wire_layout(name), nullptr) << name;
    EXPECT_EQ(wire_layout(name), layout_from_lcm_file(name)) << name;
    ++types;
  }
  EXPECT_GE(types, 13);
  EXPECT_EQ(wire_layout("no_such_t"), nullptr);
}

qdwire::eval_result_t sample_result() {
  qdwire::eval_result_t r{};
  r.worker_id = "w";
  r.count = 2;
  r.descriptor_dim = 2;
  r.fitness = {1, 2};
  r.n_descriptor_values = 4;
  r.descriptors = {1, 2, 3, 4};
  r.valid = {1, 0};
  return r;
}

TEST(WireGuard, AcceptsEveryValidEncodingAndRejectsEveryTruncation) {
  qdwire::master_status_t s{};
  s.experiment = "e";
  s.n_reject_reasons = 2;
  s.reject_reasons = {"a", "bb"};
  s.reject_counts = {1, 2};
  const std::vector<std::pair<const char*, std::vector<uint8_t>>> cases = {
      {"eval_result_t", encode_message(sample_result())}, {"master_status_t", encode_message(s)}};
  for (const auto& [name, bytes] : cases) {
    EXPECT_TRUE(wire_fits(wire_layout(name), bytes.data(), bytes.size())) << name;
    for (size_t n = 0; n < bytes.size(); ++n)
      EXPECT_FALSE(wire_fits(wire_layout(name), bytes.data(), n)) << name << " cut at " << n;
    std::vector<uint8_t> longer = bytes;
    longer.push_back(0);
    EXPECT_FALSE(wire_fits(wire_layout(name), longer.data(), longer.size())) << name;
  }
}

TEST(WireGuard, HugeDeclaredLengthIsRejectedBeforeAnyAllocation) {
  std::vector<uint8_t> b = encode_message(sample_result());
  qdwire::eval_result_t r;
  ASSERT_TRUE(decode_exact(b.data(), b.size(), r));
  // The count field follows: 8 hash + 8 + 8 + 4 + 8 + (4+2) + 4 + (4+1) bytes.
  const size_t count_at = 8 + 8 + 8 + 4 + 8 + 6 + 4 + 5;
  b[count_at] = 0x7F;  // count = 0x7F000002
  EXPECT_FALSE(decode_exact(b.data(), b.size(), r));
  b[count_at] = 0xFF;  // negative
  EXPECT_FALSE(decode_exact(b.data(), b.size(), r));
}

TEST(WireGuard, RandomBytesNeverDecodeAndNeverThrow) {
  Rng rng(derive_key(5, 5));
  qdwire::eval_batch_t u;
  qdwire::eval_result_t r;
  qdwire::worker_heartbeat_t h;
  for (int i = 0; i < 20000; ++i) {
    std::vector<uint8_t> b(rng.index(200));
    for (auto& x : b) x = static_cast<uint8_t>(rng.next_u64());
    EXPECT_FALSE(decode_exact(b.data(), b.size(), u));
    EXPECT_FALSE(decode_exact(b.data(), b.size(), r));
    EXPECT_FALSE(decode_exact(b.data(), b.size(), h));
  }
}

}  // namespace
}  // namespace qdfleet
