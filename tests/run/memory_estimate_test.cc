// The memory estimate: configs a machine cannot hold are refused before anything is
// allocated, with the estimate in the message; the estimate tracks what is allocated.
#include "master/run/memory_estimate.h"

#include <gtest/gtest.h>
#include <malloc.h>

#include <filesystem>

#include "common/config_error.h"
#include "master/run/experiment.h"
#include "master/run/experiment_config.h"

namespace qdfleet {
namespace {

const char* kArm = R"(
task { name: "arm" arm { dof: 20 } }
archive { grid { shape: [100, 100] } }
emitter { map_elites { batch_size: 64 } }
budget { max_evaluations: 64 }
)";

config::ExperimentConfig arm_with(const std::string& fragment) {
  config::ExperimentConfig cfg = parse_config_text(kArm, "base");
  overlay_config(parse_config_text(fragment, "set"), cfg);
  return cfg;
}

std::string refusal(const config::ExperimentConfig& cfg, uint64_t limit) {
  SetupOptions setup;
  setup.memory_limit = limit;
  try {
    Experiment::create(cfg, setup);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// A sanitized build allocates with the sanitizer's own allocator (GCC says so with
// __SANITIZE_*__, clang with __has_feature).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define QD_SANITIZER_HEAP 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define QD_SANITIZER_HEAP 1
#endif
#endif

#ifdef QD_SANITIZER_HEAP
// The sanitizer runtimes' allocator statistics (sanitizer/allocator_interface.h, a header
// GCC does not ship).
extern "C" size_t __sanitizer_get_current_allocated_bytes();
#endif

// Bytes allocated now: glibc's count, or the sanitizer's own allocator's, which glibc does
// not see.
uint64_t heap_bytes() {
#ifdef QD_SANITIZER_HEAP
  return __sanitizer_get_current_allocated_bytes();
#else
  const struct mallinfo2 m = mallinfo2();
  return m.uordblks + m.hblkhd;
#endif
}

TEST(MemoryEstimate, ConfigsTooBigForTheMachineAreRefusedBeforeAllocating) {
  const uint64_t limit = 4ull << 30;  // a 4 GiB machine
  // Each would allocate tens of gigabytes (or run k-means for hours) before failing.
  for (const char* fragment : {"archive { grid { shape: [46340, 46340] } }",
                               "archive { cvt { cells: 100000000 samples: 100000000 } }",
                               "archive { cvt { cells: 1000 samples: 200000000 } }",
                               "task { arm { dof: 100000 } } emitter { map_elites { batch_size: 16384 } }"}) {
    const std::string err = refusal(arm_with(fragment), limit);
    EXPECT_NE(err.find("needs about"), std::string::npos) << fragment << ": " << err;
    EXPECT_NE(err.find("--max-memory 4.0 GiB"), std::string::npos) << err;
  }
  EXPECT_EQ(refusal(arm_with(""), limit), "");
}

TEST(MemoryEstimate, CheckpointsTooLargeForOneMessageAreRefusedBeforeTheRun) {
  auto humanoid = [](const std::string& emitter, const std::string& output) {
    return parse_config_text(
        "name: \"big\" task { name: \"humanoidtrap\" robot { episode_length: 1000 hidden_sizes: [256, 256] "
        "policy_head: TANH_GAUSSIAN } } archive { grid { shape: [8, 8] } } emitter { " + emitter + " } "
        "budget { max_evaluations: 10 } " + output, "test");
  };
  auto refusal_of = [](const config::ExperimentConfig& c) {
    try {
      check_memory(estimate_memory(c, make_task_spec(c.task())), 1ull << 50);
    } catch (const ConfigError& error) {
      return std::string(error.what());
    }
    return std::string();
  };
  // A PGA-ME buffer of 1e7 Humanoid transitions (4.4 GB) cannot be checkpointed at all, not
  // even in the final checkpoint of a run without periodic ones.
  const std::string big_buffer = "pga_me { learner { replay_buffer_size: 10000000 } }";
  for (const char* output : {"output { checkpoint_every: 10 }", "output { checkpoint_every: 0 }"}) {
    config::ExperimentConfig pga = humanoid(big_buffer, output);
    pga.mutable_task()->mutable_robot()->clear_policy_head();
    EXPECT_NE(refusal_of(pga).find("a checkpoint would hold about"), std::string::npos) << output << refusal_of(pga);
    EXPECT_NE(refusal_of(pga).find("replay_buffer_size"), std::string::npos) << refusal_of(pga);
  }
  // 80 SAC agents with buffers of 1e5 Humanoid transitions (3.5 GB of buffers): the buffers
  // are the checkpoint's attachments, outside its message, so periodic checkpoints are
  // written and resume; the estimate counts them once.
  for (const char* output : {"output { checkpoint_every: 10 }", "output { checkpoint_every: 0 }"})
    EXPECT_EQ(refusal_of(humanoid("pbt_me { }", output)), "") << output;
  const config::ExperimentConfig paper = humanoid("pbt_me { }", "output { checkpoint_every: 10 }");
  const MemoryEstimate p = estimate_memory(paper, make_task_spec(paper.task()));
  EXPECT_LT(p.checkpoint_message_bytes, 1ull << 30);
  EXPECT_GT(p.emitter_checkpoint_bytes, 3ull << 30);
  // The reduced configs write resumable checkpoints of a few hundred MB.
  const config::ExperimentConfig reduced =
      load_config(std::string(QD_SOURCE_DIR) + "/deploy/configs/pbt_me/reduced/pbt_me_sac_ant_uni.pbtxt");
  const MemoryEstimate r = estimate_memory(reduced, make_task_spec(reduced.task()));
  EXPECT_GT(r.checkpoint_message_bytes, 0u);
  EXPECT_LT(r.checkpoint_message_bytes, 1ull << 30);
}

TEST(MemoryEstimate, NamesThePartThatIsLarge) {
  const TaskSpec spec = make_task_spec(arm_with("").task());
  const MemoryEstimate cvt = estimate_memory(arm_with("archive { cvt { cells: 1000 samples: 200000000 } }"), spec);
  EXPECT_GT(cvt.cvt_setup_bytes, 2 * (cvt.archive_bytes + cvt.batch_bytes));
  const MemoryEstimate batch =
      estimate_memory(arm_with("emitter { map_elites { batch_size: 1000000 } }"), spec);
  EXPECT_GT(batch.batch_bytes, 100 * batch.archive_bytes);
  EXPECT_NE(batch.describe().find("a generation's candidates"), std::string::npos);
  // A grid whose cell count overflows 64 bits saturates instead of wrapping to a small number.
  const MemoryEstimate huge = estimate_memory(
      arm_with("task { arm { dof: 20 } } archive { grid { shape: [4000000000, 4000000000, 4000000000] } }"),
      make_task_spec(arm_with("").task()));
  EXPECT_EQ(huge.peak_bytes(), UINT64_MAX);
}

TEST(MemoryEstimate, CoversWhatTheArchiveAllocates) {
  const config::ExperimentConfig cfg = arm_with("archive { grid { shape: [1000, 1000] } }");
  const MemoryEstimate estimate = estimate_memory(cfg, make_task_spec(cfg.task()));
  const uint64_t before = heap_bytes();
  Experiment e = Experiment::create(cfg);
  const uint64_t allocated = heap_bytes() - before;
  EXPECT_GE(estimate.archive_bytes, allocated);
  EXPECT_LE(estimate.archive_bytes, 2 * allocated);
}

TEST(MemoryEstimate, ShippedConfigsFitASmallMachine) {
  int checked = 0;
  for (const auto& entry :
       std::filesystem::recursive_directory_iterator(std::string(QD_SOURCE_DIR) + "/deploy/configs")) {
    if (entry.path().extension() != ".pbtxt") continue;
    const config::ExperimentConfig cfg = load_config(entry.path().string());
    const MemoryEstimate e = estimate_memory(cfg, make_task_spec(cfg.task()));
    // The paper-size PBT populations (80 agents with buffers of 1e5) need more; the rest fit
    // a small machine.
    const std::string path = entry.path().string();
    const bool paper_population = path.find("/pbt_me/pbt") != std::string::npos;
    EXPECT_LT(e.peak_bytes(), (paper_population ? 12ull : 4ull) << 30) << entry.path() << ": " << e.describe();
    EXPECT_NO_THROW(check_memory(e, 1ull << 50)) << entry.path() << ": " << e.describe();  // checkpoints fit
    ++checked;
  }
  EXPECT_GE(checked, 20);
}

TEST(MemoryEstimate, ParsesSizes) {
  EXPECT_EQ(parse_bytes("8G", "--max-memory"), 8ull << 30);
  EXPECT_EQ(parse_bytes("512M", "--max-memory"), 512ull << 20);
  EXPECT_EQ(parse_bytes("1.5K", "--max-memory"), 1536u);
  EXPECT_EQ(parse_bytes("4096", "--max-memory"), 4096u);
  for (const char* bad : {"", "G", "-1G", "8Q", "0", "1e30"})
    EXPECT_THROW(parse_bytes(bad, "--max-memory"), ConfigError) << bad;
  EXPECT_EQ(format_bytes(1536), "1.5 KiB");
  EXPECT_GT(machine_memory_bytes(), 0u);
}

}  // namespace
}  // namespace qdfleet
