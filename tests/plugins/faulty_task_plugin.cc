// A task plugin that misbehaves on demand, for the tests of the plugin loader and of a
// fleet's isolation of a broken task. Task "faulty": 4 genes in [0, 1], fitness -|x|^2,
// descriptor (x0, x1). Parameters:
//   fault=none|crash|hang|error|nan|overrun|steps   what goes wrong, on the candidates whose
//   every=K                                         episode seed is a multiple of K (1: all)
//   shape=broken                                    declares an empty descriptor box
//   mark=PATH                                       creates the file PATH before each fault
//                                                   strikes (a test's sign that one has)
// Built several times (tests/plugins/CMakeLists.txt): FAULTY_ABI, FAULTY_NAME and
// FAULTY_NO_ENTRY make the variants a host must refuse, FAULTY_VERSION another build of the
// same task.
#include <qdfleet/task.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>
#include <thread>

#ifndef FAULTY_ABI
#define FAULTY_ABI QDFLEET_TASK_ABI_VERSION
#endif
#ifndef FAULTY_NAME
#define FAULTY_NAME "faulty"
#endif
#ifndef FAULTY_VERSION
#define FAULTY_VERSION "1"
#endif

namespace {

struct Task {
  std::string fault = "none";
  long every = 1;
  std::string mark;
  float lower[4] = {0, 0, 0, 0}, upper[4] = {1, 1, 1, 1};
  double descriptor_lower[2] = {0, 0}, descriptor_upper[2] = {1, 1};
  qdfleet_task_info info{};
};

void* create_task(const char* parameters, char* error, size_t error_size) {
  Task* task = new Task;
  std::istringstream in(parameters);
  std::string item;
  while (in >> item) {
    const size_t eq = item.find('=');
    const std::string key = item.substr(0, eq), value = eq == std::string::npos ? "" : item.substr(eq + 1);
    if (key == "fault" && (value == "none" || value == "crash" || value == "hang" || value == "error" ||
                           value == "nan" || value == "overrun" || value == "steps")) {
      task->fault = value;
    } else if (key == "every" && std::atol(value.c_str()) > 0) {
      task->every = std::atol(value.c_str());
    } else if (key == "mark" && !value.empty()) {
      task->mark = value;
    } else if (key == "shape" && value == "broken") {
      task->descriptor_upper[1] = 0;
    } else {
      std::snprintf(error, error_size, "bad parameter '%s'", item.c_str());
      delete task;
      return nullptr;
    }
  }
  qdfleet_task_info& info = task->info;
  info.genotype_dim = 4;
  info.genotype_lower = task->lower;
  info.genotype_upper = task->upper;
  info.descriptor_dim = 2;
  info.descriptor_lower = task->descriptor_lower;
  info.descriptor_upper = task->descriptor_upper;
  info.qd_offset = 4;
  info.episode_length = task->fault == "steps" ? 10 : 0;
  return task;
}

void destroy_task(void* task) { delete static_cast<Task*>(task); }
const qdfleet_task_info* task_info(const void* task) { return &static_cast<const Task*>(task)->info; }
void* create_evaluator(const void* task, char*, size_t) { return const_cast<void*>(task); }
void destroy_evaluator(void*) {}

int evaluate(void* evaluator, const float* genotypes, int32_t count, const int64_t* seeds, double* fitness,
             double* descriptors, uint8_t* valid, int32_t* steps, char* error, size_t error_size) {
  const Task& task = *static_cast<const Task*>(evaluator);
  for (int32_t i = 0; i < count; ++i) {
    const float* x = genotypes + 4 * i;
    fitness[i] = -(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3]);
    descriptors[2 * i] = x[0];
    descriptors[2 * i + 1] = x[1];
    valid[i] = 1;
    if (steps != nullptr) steps[i] = 10;
    if (static_cast<uint64_t>(seeds[i]) % static_cast<uint64_t>(task.every) != 0) continue;
    if (!task.mark.empty()) {
      if (std::FILE* f = std::fopen(task.mark.c_str(), "w")) std::fclose(f);
    }
    if (task.fault == "crash") {
      std::abort();
    } else if (task.fault == "hang") {
      for (;;) std::this_thread::sleep_for(std::chrono::seconds(1));
    } else if (task.fault == "error") {
      std::snprintf(error, error_size, "the simulator refused candidate %d", i);
      return 1;
    } else if (task.fault == "nan") {
      fitness[i] = NAN;
    } else if (task.fault == "overrun") {
      descriptors[2 * count] = 0.5;  // one value too many
    } else if (task.fault == "steps") {
      steps[i] = 11;  // longer than the episode
    }
  }
  return 0;
}

const qdfleet_task_plugin kPlugin = {
    FAULTY_ABI, FAULTY_NAME, FAULTY_VERSION, "a task that misbehaves on demand (tests)",
    create_task, destroy_task, task_info, create_evaluator, destroy_evaluator, evaluate,
};

}  // namespace

#ifndef FAULTY_NO_ENTRY
extern "C" const qdfleet_task_plugin* qdfleet_task_plugin_entry(void) { return &kPlugin; }
#else
extern "C" QDFLEET_TASK_EXPORT const void* not_a_task_plugin(void) { return &kPlugin; }
#endif
