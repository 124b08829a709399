// Checkpoints with attachments (PBT's replay buffers, master/run/checkpoint.h): the time to
// write one atomically (SHA-256 of every attachment, fsync, rename) and to read it back
// checked, for the paper's 80 Humanoid buffers (3.5 GB, more than a protobuf message may
// hold) and a reduced population. Each run checks that what is read is what was written.
//   build/qd-bench-checkpoint   (writes under $TMPDIR, /tmp by default)
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <unistd.h>

#include "common/rng.h"
#include "master/run/checkpoint.h"

namespace qdfleet {
namespace {

// A valid checkpoint of a one-cell archive with `count` attachments of `bytes` each.
checkpoint::Checkpoint with_attachments(int count, uint64_t bytes) {
  checkpoint::Checkpoint cp;
  cp.set_format_version(kCheckpointFormat);
  cp.mutable_config()->set_name("bench");
  checkpoint::Archive* a = cp.mutable_archive();
  a->set_cells(1);
  a->set_descriptor_dim(1);
  a->set_genotype_dim(1);
  a->add_centroids(0.5);
  Rng rng(7);
  for (int i = 0; i < count; ++i) {
    std::string* s = cp.add_attachments();
    s->resize(bytes);
    for (uint64_t j = 0; j + 8 <= bytes; j += 8) {
      const uint64_t word = rng.next_u64();
      std::memcpy(s->data() + j, &word, 8);
    }
  }
  return cp;
}

void BM_CheckpointWithAttachments(benchmark::State& state) {
  const int count = static_cast<int>(state.range(0));
  const uint64_t bytes = static_cast<uint64_t>(state.range(1)) << 20;
  const checkpoint::Checkpoint cp = with_attachments(count, bytes);
  const char* tmp = std::getenv("TMPDIR");
  const std::string dir = std::string(tmp && *tmp ? tmp : "/tmp") + "/qd-bench-checkpoint." + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/checkpoint.pb";
  double write_s = 0, read_s = 0;
  for (auto _ : state) {
    checkpoint::Checkpoint copy = cp;  // the master writes the one it built: no copy is timed
    const auto t0 = std::chrono::steady_clock::now();
    write_checkpoint(std::move(copy), path);
    const auto t1 = std::chrono::steady_clock::now();
    const checkpoint::Checkpoint back = read_checkpoint(path);
    const auto t2 = std::chrono::steady_clock::now();
    write_s += std::chrono::duration<double>(t1 - t0).count();
    read_s += std::chrono::duration<double>(t2 - t1).count();
    if (back.attachments_size() != count || back.attachments(count - 1) != cp.attachments(count - 1)) {
      state.SkipWithError("the checkpoint read back differs from the one written");
      break;
    }
  }
  const uint64_t file_bytes = std::filesystem::file_size(path);
  std::filesystem::remove_all(dir);
  state.counters["file_GB"] = static_cast<double>(file_bytes) / 1e9;
  state.counters["write_s"] = write_s / static_cast<double>(state.iterations());
  state.counters["read_s"] = read_s / static_cast<double>(state.iterations());
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * 2 * static_cast<int64_t>(file_bytes));
}
// 80 agents x 44 MB: the paper's Humanoid buffers (1e5 transitions); 16 x 5 MB: reduced/.
BENCHMARK(BM_CheckpointWithAttachments)->Args({80, 44})->Iterations(2)->Unit(benchmark::kSecond);
BENCHMARK(BM_CheckpointWithAttachments)->Args({16, 5})->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace qdfleet
