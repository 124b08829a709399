// An example task plugin: the Rastrigin function with a two-dimensional descriptor and
// optional fitness noise, as a user would write their own task against qdfleet/task.h.
//
//   genotype    x in [-5.12, 5.12]^n (task.plugin.parameters "dimensions=N", default 10)
//   fitness     -(10 n + sum_i (x_i^2 - 10 cos(2 pi x_i)))   (0 at the optimum x = 0)
//               plus, with "noise=S", Gaussian noise of deviation S drawn from the
//               candidate's seed, so that re-evaluations with other seeds differ
//   descriptor  the mean of each half of the genes, scaled to [0, 1]
//
// Build it with the project (target example_rastrigin_task) or on its own, e.g.
//   g++ -O2 -shared -fPIC -I <qdfleet>/common/include example_rastrigin.cc -o libexample_rastrigin.so
// and run it with: qd-run deploy/examples/task_plugin/example_rastrigin.pbtxt --plugin ./libexample_rastrigin.so
#include <qdfleet/task.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <sstream>
#include <string>
#include <vector>

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr float kBound = 5.12f;

struct Task {
  int dimensions = 10;
  double noise = 0;
  std::vector<float> lower, upper;
  double descriptor_lower[2] = {0, 0}, descriptor_upper[2] = {1, 1};
  qdfleet_task_info info{};
};

// "key=value" pairs separated by spaces or commas. false with a message on anything else.
bool parse(const char* parameters, Task& task, char* error, size_t error_size) {
  std::string text(parameters);
  for (char& c : text)
    if (c == ',') c = ' ';
  std::istringstream in(text);
  std::string item;
  while (in >> item) {
    const size_t eq = item.find('=');
    const std::string key = item.substr(0, eq), value = eq == std::string::npos ? "" : item.substr(eq + 1);
    char* end = nullptr;
    if (key == "dimensions") {
      const long n = std::strtol(value.c_str(), &end, 10);
      if (value.empty() || *end != '\0' || n < 2 || n > 100000) {
        std::snprintf(error, error_size, "dimensions must be an integer in [2, 100000], got '%s'", value.c_str());
        return false;
      }
      task.dimensions = static_cast<int>(n);
    } else if (key == "noise") {
      const double s = std::strtod(value.c_str(), &end);
      if (value.empty() || *end != '\0' || !(s >= 0) || !std::isfinite(s)) {
        std::snprintf(error, error_size, "noise must be a finite number >= 0, got '%s'", value.c_str());
        return false;
      }
      task.noise = s;
    } else {
      std::snprintf(error, error_size, "unknown parameter '%s' (known: dimensions=N, noise=S)", key.c_str());
      return false;
    }
  }
  return true;
}

void* create_task(const char* parameters, char* error, size_t error_size) {
  Task* task = new (std::nothrow) Task;
  if (task == nullptr || !parse(parameters, *task, error, error_size)) {
    delete task;
    return nullptr;
  }
  const int n = task->dimensions;
  task->lower.assign(n, -kBound);
  task->upper.assign(n, kBound);
  qdfleet_task_info& info = task->info;
  info.genotype_dim = n;
  info.genotype_lower = task->lower.data();
  info.genotype_upper = task->upper.data();
  info.init_lower = nullptr;  // initial genotypes anywhere in the bounds
  info.init_upper = nullptr;
  info.descriptor_dim = 2;
  info.descriptor_lower = task->descriptor_lower;
  info.descriptor_upper = task->descriptor_upper;
  // Each term x^2 - 10 cos(2 pi x) is below 5.12^2 + 10 on the box: the worst fitness is
  // above -(10 + 36.2144) n, so this offset keeps every QD-score term positive.
  info.qd_offset = 46.2144 * n;
  info.episode_length = 0;
  return task;
}

void destroy_task(void* task) { delete static_cast<Task*>(task); }

const qdfleet_task_info* task_info(const void* task) { return &static_cast<const Task*>(task)->info; }

// The task holds everything an evaluation needs; an evaluator only points at it.
void* create_evaluator(const void* task, char*, size_t) { return const_cast<void*>(task); }

void destroy_evaluator(void*) {}

// A standard normal draw that depends on the seed alone (splitmix64, then Box-Muller).
double normal_from_seed(int64_t seed) {
  uint64_t z = static_cast<uint64_t>(seed);
  const auto next = [&z] {
    z += 0x9e3779b97f4a7c15ull;
    uint64_t x = z;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return static_cast<double>((x ^ (x >> 31)) >> 11) * 0x1.0p-53;
  };
  const double u1 = 1.0 - next(), u2 = next();  // u1 in (0, 1]
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

int evaluate(void* evaluator, const float* genotypes, int32_t count, const int64_t* seeds, double* fitness,
             double* descriptors, uint8_t* valid, int32_t* /*steps*/, char* /*error*/, size_t /*error_size*/) {
  const Task& task = *static_cast<const Task*>(evaluator);
  const int n = task.dimensions, half = n / 2;
  for (int32_t i = 0; i < count; ++i) {
    const float* x = genotypes + static_cast<size_t>(i) * n;
    double sum = 10.0 * n, first = 0, second = 0;
    for (int j = 0; j < n; ++j) {
      sum += double{x[j]} * x[j] - 10.0 * std::cos(2.0 * kPi * x[j]);
      (j < half ? first : second) += x[j];
    }
    fitness[i] = -sum + (task.noise > 0 ? task.noise * normal_from_seed(seeds[i]) : 0.0);
    descriptors[2 * i] = (first / half + kBound) / (2 * kBound);
    descriptors[2 * i + 1] = (second / (n - half) + kBound) / (2 * kBound);
    valid[i] = 1;
  }
  return 0;
}

const qdfleet_task_plugin kPlugin = {
    QDFLEET_TASK_ABI_VERSION,
    "example_rastrigin",
    "1",
    "Rastrigin with the means of the two halves of the genes as descriptor (the example plugin)",
    create_task,
    destroy_task,
    task_info,
    create_evaluator,
    destroy_evaluator,
    evaluate,
};

}  // namespace

extern "C" const qdfleet_task_plugin* qdfleet_task_plugin_entry(void) { return &kPlugin; }
