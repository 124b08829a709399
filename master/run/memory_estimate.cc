#include "master/run/memory_estimate.h"

#include "master/archive/archive.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "common/config_error.h"
#include "master/emitters/registry.h"

namespace qdfleet {

namespace {

// Saturating arithmetic: a grid of 2^40 cells must read as "too big", not wrap around.
uint64_t mul(uint64_t a, uint64_t b) { return (a != 0 && b > UINT64_MAX / a) ? UINT64_MAX : a * b; }
uint64_t add(uint64_t a, uint64_t b) { return b > UINT64_MAX - a ? UINT64_MAX : a + b; }

uint64_t archive_cells(const config::ArchiveConfig& a) {
  if (a.has_cvt()) return a.cvt().cells();
  uint64_t cells = 1;
  for (uint32_t n : a.grid().shape()) cells = mul(cells, n);
  return cells;
}

// A cgroup v2 or v1 limit, 0 when there is none.
uint64_t cgroup_limit() {
  for (const char* path : {"/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"}) {
    std::ifstream in(path);
    std::string text;
    if (in >> text && text != "max") {
      const unsigned long long v = std::strtoull(text.c_str(), nullptr, 10);
      if (v > 0) return v;
    }
  }
  return 0;
}

}  // namespace

uint64_t MemoryEstimate::peak_bytes() const {
  const uint64_t run = add(add(archive_bytes, checkpoint_bytes), add(batch_bytes, emitter_bytes));
  return std::max(run, cvt_setup_bytes);
}

std::string MemoryEstimate::describe() const {
  std::string s = "archive " + format_bytes(archive_bytes) + " (" + std::to_string(cells) + " cells)";
  s += ", checkpoint " + format_bytes(checkpoint_bytes);
  if (cvt_setup_bytes > 0) s += ", CVT set-up " + format_bytes(cvt_setup_bytes);
  s += ", a generation's candidates " + format_bytes(batch_bytes);
  if (emitter_bytes > 0) s += ", emitter state " + format_bytes(emitter_bytes);
  return s;
}

MemoryEstimate estimate_memory(const config::ExperimentConfig& config, const TaskSpec& spec) {
  const uint64_t d = static_cast<uint64_t>(spec.descriptor_dim);
  const uint64_t g = static_cast<uint64_t>(spec.genotype_dim);
  MemoryEstimate e;
  e.cells = archive_cells(config.archive());
  // Per cell: fitness, descriptor (double), genotype (float), its centroid (double, grid
  // and CVT alike), filled flag, selection list (up to twice its size as it grows),
  // insertion scratch (two ints), elite id, digest and recipe; CVT cells also the centroid's
  // norm.
  uint64_t per_cell = 8 + 8 * d + 4 * g + 8 * d + 1 + 8 + 8 + 16 + sizeof(EliteRecipe);
  if (config.archive().has_cvt()) per_cell += 8;
  e.archive_bytes = mul(e.cells, per_cell);
  // A full archive in the checkpoint message and again in its serialized bytes.
  e.checkpoint_bytes = mul(2, mul(e.cells, 4 + 8 + 16 * d + 4 * g));
  if (config.archive().has_cvt()) {
    const auto& cvt = config.archive().cvt();
    // Points, their assignment, bounds and scratch; centres with their bookkeeping.
    e.cvt_setup_bytes = add(mul(cvt.samples(), 8 * d + 4 + 8 * 4), mul(cvt.cells(), 24 * d + 16));
  }
  const EmitterFootprint f = emitter_footprint(config.emitter(), spec);
  // Genotypes in the batch, in the encoded units held for re-issue, in the messages in
  // transit and in the workers' decoded copies (embedded workers share the process);
  // fitness and descriptors back.
  e.batch_bytes = add(mul(f.candidates, mul(4, 4 * g)), mul(f.candidates, mul(2, 8 * (d + 2))));
  e.emitter_bytes = add(f.state_bytes, mul(e.cells, f.bytes_per_elite));
  e.emitter_advice = f.memory_advice;
  // The final checkpoint, and the periodic ones of checkpoint_every.
  const uint64_t saved = add(f.saved_state_bytes, mul(e.cells, f.saved_bytes_per_elite));
  e.checkpoint_message_bytes = add(mul(e.cells, 4 + 8 + 8 * d + 4 * g), saved);
  // The state, then the file's bytes; the attachments once (the file is written from them).
  e.emitter_checkpoint_bytes = add(mul(2, saved), f.saved_attachment_bytes);
  e.checkpoint_bytes = add(e.checkpoint_bytes, e.emitter_checkpoint_bytes);
  return e;
}

uint64_t machine_memory_bytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
  uint64_t physical = pages > 0 && page > 0 ? static_cast<uint64_t>(pages) * static_cast<uint64_t>(page) : 0;
  const uint64_t cgroup = cgroup_limit();
  if (cgroup > 0 && (physical == 0 || cgroup < physical)) physical = cgroup;
  return physical;
}

void check_memory(const MemoryEstimate& estimate, uint64_t limit_bytes) {
  const bool machine = limit_bytes == 0;
  if (machine) limit_bytes = machine_memory_bytes();
  // The emitter's advice when the rest would fit.
  const uint64_t emitter = add(estimate.emitter_bytes, estimate.emitter_checkpoint_bytes);
  const bool advise_emitter = !estimate.emitter_advice.empty() &&
                              (emitter >= estimate.peak_bytes() || estimate.peak_bytes() - emitter <= limit_bytes);
  if (limit_bytes > 0 && estimate.peak_bytes() > limit_bytes)
    throw ConfigError("config: needs about " + format_bytes(estimate.peak_bytes()) + " of memory (" +
                    estimate.describe() + "), more than " +
                    (machine ? "this machine's " + format_bytes(limit_bytes) +
                                   " (give --max-memory to set another limit)"
                             : "--max-memory " + format_bytes(limit_bytes)) +
                    "; " + (advise_emitter ? estimate.emitter_advice : "use fewer cells, samples or candidates a generation"));
  if (estimate.checkpoint_message_bytes > kMaxCheckpointMessageBytes)
    throw ConfigError("config: a checkpoint would hold about " + format_bytes(estimate.checkpoint_message_bytes) +
                      " (the archive and the emitter's state), more than the " +
                      format_bytes(kMaxCheckpointMessageBytes) +
                      " a checkpoint can hold (every run writes one at its end); " +
                      (estimate.emitter_advice.empty() ? "use fewer agents or a smaller replay_buffer_size"
                                                       : estimate.emitter_advice));
}

uint64_t parse_bytes(const std::string& text, const std::string& option) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  double scale = 1;
  const std::string unit = end ? std::string(end) : std::string();
  if (unit == "K" || unit == "k") scale = 1024.0;
  else if (unit == "M") scale = 1024.0 * 1024;
  else if (unit == "G") scale = 1024.0 * 1024 * 1024;
  else if (unit == "T") scale = 1024.0 * 1024 * 1024 * 1024;
  else if (!unit.empty()) scale = -1;
  if (end == text.c_str() || scale < 0 || !std::isfinite(v) || v <= 0 || v * scale >= 1.8e19)
    throw ConfigError(option + ": expected a size such as 8G, 512M or 1073741824, got '" + text + "'");
  return static_cast<uint64_t>(v * scale);
}

std::string format_bytes(uint64_t bytes) {
  if (bytes == UINT64_MAX) return "more than 16 EiB";
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  double v = static_cast<double>(bytes);
  int u = 0;
  while (v >= 1024 && u < 6) {
    v /= 1024;
    ++u;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.1f %s", v, units[u]);
  return buf;
}

}  // namespace qdfleet
