// Checkpoint files: the checksum refuses every damaged file (attachments included), and the
// validation refuses intact files whose contents cannot be an archive (cells twice, elites
// in the wrong cell, non-finite values, inconsistent sizes and counters).
#include <gtest/gtest.h>

#include <random>

#include "common/config_error.h"
#include "master/run/checkpoint.h"
#include "master/run/experiment_config.h"
#include "tests/run/in_process_fleet.h"

namespace qdfleet {
namespace {

const char* kGridConfig = R"(
name: "t"
seed: 3
task { name: "arm" arm { dof: 6 } }
archive { grid { shape: [10, 10] } }
emitter { map_elites { batch_size: 32 isoline { iso_sigma: 0.01 line_sigma: 0.1 } } }
budget { max_evaluations: 640 }
output { checkpoint_every: 0 }
)";

const char* kCvtConfig = R"(
name: "t"
seed: 3
task { name: "arm" arm { dof: 6 } }
archive { cvt { cells: 40 samples: 2000 } }
emitter { map_elites { batch_size: 32 isoline { iso_sigma: 0.01 line_sigma: 0.1 } } }
budget { max_evaluations: 640 }
output { checkpoint_every: 0 }
)";

checkpoint::Checkpoint finished_run(const char* config) {
  Experiment e = Experiment::create(parse_config_text(config, "test"));
  return run_in_process(e, 1).checkpoint;
}

// Parses and restores, as --resume and qd-archive do.
void load(const std::string& bytes) {
  Experiment::resume(parse_checkpoint(bytes, "cp"), config::ExperimentConfig());
}

// Refused with a ConfigError whose message contains `reason`.
void expect_refused(const std::string& bytes, const std::string& what, const std::string& reason) {
  try {
    load(bytes);
    ADD_FAILURE() << "accepted: " << what;
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(reason), std::string::npos) << what << ": " << e.what();
  }
}

TEST(CheckpointFile, RoundTripsAndEndsWithItsChecksum) {
  const checkpoint::Checkpoint cp = finished_run(kGridConfig);
  const std::string bytes = checkpoint_bytes(cp);
  const checkpoint::Checkpoint back = parse_checkpoint(bytes, "cp");
  EXPECT_EQ(back.archive().SerializeAsString(), cp.archive().SerializeAsString());
  EXPECT_EQ(back.sha256().size(), 32u);
  EXPECT_NO_THROW(load(bytes));
  // Without its checksum the same message is refused.
  checkpoint::Checkpoint bare = cp;
  bare.clear_sha256();
  expect_refused(bare.SerializeAsString(), "no checksum", "no SHA-256 checksum at its end");
}

// Every damage a disk, a copy or an editor can do: a flipped bit, a changed byte, a cut
// tail, extra bytes, a zeroed block. Each must be refused (the checksum covers every byte,
// itself included), never accepted with different contents.
TEST(CheckpointFile, EveryCorruptionOfTheBytesIsRefused) {
  const std::string good = checkpoint_bytes(finished_run(kCvtConfig));
  std::mt19937_64 rng(12345);
  const auto pick = [&](size_t n) { return static_cast<size_t>(rng() % n); };
  int tried = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string bad = good;
    switch (trial % 5) {
      case 0: bad[pick(bad.size())] ^= static_cast<char>(1 << pick(8)); break;
      case 1: {
        const size_t at = pick(bad.size());
        const char was = bad[at];
        do bad[at] = static_cast<char>(rng()); while (bad[at] == was);
        break;
      }
      case 2: bad.resize(pick(bad.size())); break;
      case 3: bad += std::string(1 + pick(40), static_cast<char>(rng())); break;
      case 4: {
        const size_t at = pick(bad.size()), n = std::min<size_t>(1 + pick(64), bad.size() - at);
        if (bad.compare(at, n, std::string(n, '\0')) == 0) continue;  // already zero
        std::fill_n(bad.begin() + static_cast<std::ptrdiff_t>(at), n, '\0');
        break;
      }
    }
    ++tried;
    expect_refused(bad, "corruption " + std::to_string(trial), "damaged checkpoint");
  }
  EXPECT_GT(tried, 2900);
}

// Intact files (checksum recomputed) whose contents are wrong.
TEST(CheckpointFile, ContentsThatCannotBeAnArchiveAreRefused) {
  const checkpoint::Checkpoint good = finished_run(kGridConfig);
  ASSERT_GE(good.archive().filled_cells_size(), 3);
  using A = checkpoint::Archive;
  using C = checkpoint::Checkpoint;
  const auto refused = [&](const std::string& reason, auto&& edit) {
    checkpoint::Checkpoint cp = good;
    edit(*cp.mutable_archive(), cp);
    expect_refused(checkpoint_bytes(cp), reason, reason);
  };
  refused("listed twice", [](A& a, C&) { a.set_filled_cells(1, a.filled_cells(0)); });
  refused("out of range", [](A& a, C&) { a.set_filled_cells(0, a.cells()); });
  refused("has a descriptor of cell", [](A& a, C&) {  // two elites swapped between cells
    const uint32_t c0 = a.filled_cells(0);
    a.set_filled_cells(0, a.filled_cells(1));
    a.set_filled_cells(1, c0);
  });
  refused("non-finite elite fitness", [](A& a, C&) { a.set_fitness(0, std::nan("")); });
  refused("non-finite elite descriptors", [](A& a, C&) { a.set_descriptors(0, HUGE_VAL); });
  refused("non-finite elite genotypes", [](A& a, C&) { a.set_genotypes(2, std::nanf("")); });
  refused("inconsistent sizes", [](A& a, C&) { a.mutable_fitness()->RemoveLast(); });
  refused("inconsistent sizes", [](A& a, C&) { a.mutable_genotypes()->RemoveLast(); });
  refused("centroids of the wrong size", [](A& a, C&) { a.mutable_centroids()->RemoveLast(); });
  refused("do not match the task", [](A& a, C&) {
    a.set_genotype_dim(a.genotype_dim() + 1);
    for (int i = 0; i < a.filled_cells_size(); ++i) a.add_genotypes(0.0f);
  });
  refused("more elites than evaluations", [](A&, C& cp) { cp.set_evaluations(1); });
  refused("no config or archive", [](A&, C& cp) { cp.clear_config(); });
  refused("format 1", [](A&, C& cp) { cp.set_format_version(1); });
  refused("invalid loop time", [](A&, C& cp) { cp.set_loop_seconds(-1); });
}

TEST(CheckpointFile, CvtCentroidsMustPlaceEachEliteInItsCell) {
  const checkpoint::Checkpoint good = finished_run(kCvtConfig);
  EXPECT_NO_THROW(load(checkpoint_bytes(good)));
  // Moving the centroids moves the cells: the stored elites no longer sit in theirs.
  checkpoint::Checkpoint cp = good;
  auto& c = *cp.mutable_archive()->mutable_centroids();
  std::rotate(c.begin(), c.begin() + 2, c.end());
  expect_refused(checkpoint_bytes(cp), "rotated centroids", "has a descriptor of cell");
}

// State too large for a protobuf message (PBT's replay buffers) goes in attachments: their
// bytes first, then the message listing their sizes and checksums, then its size and a tag.
TEST(CheckpointFile, AttachmentsPrecedeTheMessageAndEveryByteOfThemIsChecked) {
  const checkpoint::Checkpoint cp = finished_run(kGridConfig);
  checkpoint::Checkpoint plain_back;  // without attachments: the message alone, as protoc reads it
  EXPECT_TRUE(plain_back.ParseFromString(checkpoint_bytes(cp)));
  checkpoint::Checkpoint with = cp;
  for (const std::string& a : {std::string("first"), std::string(1000, 'x'), std::string()}) with.add_attachments(a);
  const std::string bytes = checkpoint_bytes(with);
  EXPECT_EQ(bytes.compare(0, 1005, "first" + std::string(1000, 'x')), 0);
  EXPECT_EQ(bytes.substr(bytes.size() - 8), "QDATTACH");
  const checkpoint::Checkpoint back = parse_checkpoint(bytes, "cp");
  ASSERT_EQ(back.attachments_size(), 3);
  EXPECT_EQ(back.attachments(1), std::string(1000, 'x'));
  EXPECT_EQ(back.attachments(2), "");
  EXPECT_EQ(back.attachment_info_size(), 3);
  EXPECT_EQ(back.archive().SerializeAsString(), cp.archive().SerializeAsString());
  EXPECT_EQ(checkpoint_bytes(back), bytes);  // read back and written again: the same file
  // MAP-Elites keeps no attachments: a resume with some is refused.
  try {
    Experiment::resume(back, config::ExperimentConfig());
    ADD_FAILURE() << "resumed with attachments";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("3 attachments to the emitter's state, which has none"), std::string::npos)
        << e.what();
  }
  // Every damage is refused, in the attachments, the message or the footer.
  std::mt19937_64 rng(54321);
  const auto pick = [&](size_t n) { return static_cast<size_t>(rng() % n); };
  for (int trial = 0; trial < 2000; ++trial) {
    std::string bad = bytes;
    const size_t at = trial < 200 ? pick(1005) : trial < 400 ? bad.size() - 1 - pick(16) : pick(bad.size());
    switch (trial % 3) {
      case 0: bad[at] ^= static_cast<char>(1 << pick(8)); break;
      case 1: bad.resize(at); break;
      case 2: bad.insert(at, 1, static_cast<char>(rng())); break;
    }
    try {
      parse_checkpoint(bad, "cp");
      ADD_FAILURE() << "accepted corruption " << trial;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("damaged checkpoint"), std::string::npos) << trial << ": " << e.what();
    }
  }
  // On disk, read in place.
  char tmpl[] = "/tmp/qdfleet-cp-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  write_checkpoint(with, dir + "/checkpoint.pb");
  EXPECT_EQ(std::filesystem::file_size(dir + "/checkpoint.pb"), bytes.size());
  EXPECT_EQ(read_checkpoint(dir + "/checkpoint.pb").attachments(0), "first");
  std::filesystem::remove_all(dir);
}

TEST(CheckpointFile, WriteLeavesTheOldFileWhenItFails) {
  char tmpl[] = "/tmp/qdfleet-cp-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const checkpoint::Checkpoint cp = finished_run(kGridConfig);
  write_checkpoint(cp, dir + "/checkpoint.pb");
  EXPECT_NO_THROW(read_checkpoint(dir + "/checkpoint.pb"));
  EXPECT_THROW(write_checkpoint(cp, dir + "/missing/checkpoint.pb"), OutputError);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1);  // no temp left
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace qdfleet
