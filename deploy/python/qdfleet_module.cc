// The Python binding's native half (_qdfleet): Python functions as the evaluators of
// external tasks (worker/evaluators/external_evaluator.h), qd-run and qd-worker as calls,
// and checkpoints as numpy arrays. qdfleet/__init__.py is the user-facing half.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "common/cli.h"
#include "common/durable_file.h"
#include "common/config_error.h"
#include "common/sha256.h"
#include "common/tasks/task_plugin.h"
#include "common/tasks/task_table.h"
#include "master/archive/metrics.h"
#include "deploy/embedded/qd_run.h"
#include "master/run/checkpoint.h"
#include "master/run/experiment.h"
#include "master/run/experiment_config.h"
#include "worker/evaluators/evaluator_registry.h"
#include "worker/evaluators/external_evaluator.h"
#include "worker/worker_program.h"

namespace py = pybind11;
using namespace qdfleet;

namespace {

// A Python callable shared by the evaluators of every worker thread. The last owner may
// drop it on any thread, so it takes the GIL to release the object.
struct PythonFunction {
  py::object callable;
  bool takes_seeds;
  ~PythonFunction() {
    if (!Py_IsInitialized()) {  // dropped after the interpreter ended (at exit): leak it
      callable.release();
      return;
    }
    py::gil_scoped_acquire gil;
    callable = py::object();
  }
};

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t k = 0; k < a.ndim(); ++k) s += (k ? ", " : "") + std::to_string(a.shape(k));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// `value` as a C-contiguous array of T with exactly `shape`, or a runtime_error naming the
// return value, what it should be and what it is. `kinds`: the numpy dtype kinds taken.
template <typename T>
py::array_t<T, py::array::c_style> checked(const py::handle& value, const char* what,
                                           const std::vector<py::ssize_t>& shape, const std::string& kinds,
                                           const char* kind_text) {
  py::array a = py::array::ensure(value);
  if (!a) throw std::runtime_error(std::string(what) + " is not an array (" + std::string(py::str(py::type::of(value))) + ")");
  const char kind = a.dtype().kind();
  if (kinds.find(kind) == std::string::npos)
    throw std::runtime_error(std::string(what) + " has dtype " + std::string(py::str(a.dtype())) + "; it must hold " +
                             kind_text);
  bool same = a.ndim() == static_cast<py::ssize_t>(shape.size());
  for (size_t k = 0; same && k < shape.size(); ++k) same = a.shape(static_cast<py::ssize_t>(k)) == shape[k];
  if (!same) {
    std::string expected = "(";
    for (size_t k = 0; k < shape.size(); ++k) expected += (k ? ", " : "") + std::to_string(shape[k]);
    expected += shape.size() == 1 ? ",)" : ")";
    throw std::runtime_error(std::string(what) + " has shape " + shape_text(a) + ", expected " + expected);
  }
  auto converted = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(a);
  if (!converted) throw std::runtime_error(std::string(what) + " cannot be read as " + kind_text);
  return converted;
}

// Evaluates a unit by calling the Python function once with all its genotypes (a float32
// array, one row a candidate): evaluate(genotypes[, seeds]) -> (fitness, descriptors,
// valid[, steps]). Anything else it returns, or raises, fails the unit with the reason.
// Its worker thread keeps one Python thread state from the first call to the evaluator's
// end, so the function's threading.local data (a simulator per thread) lives that long.
class PythonEvaluator final : public Evaluator {
 public:
  PythonEvaluator(std::shared_ptr<PythonFunction> function, const TaskSpec& spec)
      : function_(std::move(function)), spec_(spec) {}
  ~PythonEvaluator() override {
    if (kept_thread_state_ && std::this_thread::get_id() == thread_ && Py_IsInitialized()) {
      py::gil_scoped_acquire gil;
      gil.dec_ref();  // the reference the first call took: the thread state ends with this scope
    }
  }
  int genotype_dim() const override { return spec_.genotype_dim; }
  int descriptor_dim() const override { return spec_.descriptor_dim; }
  bool runs_episodes() const override { return spec_.episode_length > 0; }

  void evaluate(const float* genotypes, int count, const int64_t* seeds, double* fitness, double* descriptors,
                uint8_t* valid, int32_t* steps) override {
    const int g = spec_.genotype_dim, d = spec_.descriptor_dim;
    const bool episodes = spec_.episode_length > 0;
    py::gil_scoped_acquire gil;
    if (!kept_thread_state_) {
      gil.inc_ref();
      kept_thread_state_ = true;
      thread_ = std::this_thread::get_id();
    }
    try {
      py::array_t<float> x({static_cast<py::ssize_t>(count), static_cast<py::ssize_t>(g)});
      std::memcpy(x.mutable_data(), genotypes, sizeof(float) * static_cast<size_t>(count) * g);
      py::object out;
      if (function_->takes_seeds) {
        py::array_t<int64_t> s(static_cast<py::ssize_t>(count));
        std::memcpy(s.mutable_data(), seeds, sizeof(int64_t) * static_cast<size_t>(count));
        out = function_->callable(x, s);
      } else {
        out = function_->callable(x);
      }
      const size_t expected = episodes ? 4 : 3;
      if (!py::isinstance<py::tuple>(out) || py::len(out) != expected)
        throw std::runtime_error(std::string("the function must return a tuple ") +
                                 (episodes ? "(fitness, descriptors, valid, steps)" : "(fitness, descriptors, valid)") +
                                 ", it returned " +
                                 (py::isinstance<py::tuple>(out) ? "a tuple of " + std::to_string(py::len(out))
                                                                 : std::string(py::str(py::type::of(out)))));
      const py::tuple t = out.cast<py::tuple>();
      const py::ssize_t n = count;
      const auto f = checked<double>(t[0], "fitness", {n}, "fiu", "real numbers");
      const auto b = checked<double>(t[1], "descriptors", {n, d}, "fiu", "real numbers");
      std::memcpy(fitness, f.data(), sizeof(double) * count);
      std::memcpy(descriptors, b.data(), sizeof(double) * static_cast<size_t>(count) * d);
      // Booleans, or integers read as non-zero (never narrowed first: 256 is valid).
      const py::array given_valid = py::array::ensure(t[2]);
      if (given_valid && given_valid.dtype().kind() == 'b') {
        const auto v = checked<uint8_t>(given_valid, "valid", {n}, "b", "booleans");
        std::copy_n(v.data(), count, valid);
      } else {
        const auto v = checked<int64_t>(t[2], "valid", {n}, "iu", "booleans (or integers: non-zero is valid)");
        for (int i = 0; i < count; ++i) valid[i] = v.data()[i] != 0;
      }
      if (episodes) {
        const auto k = checked<int64_t>(t[3], "steps", {n}, "iu", "integers");
        for (int i = 0; i < count; ++i) {
          const int64_t s = k.data()[i];
          if (s < 0 || s > spec_.episode_length)
            throw std::runtime_error("steps[" + std::to_string(i) + "] is " + std::to_string(s) + ", outside [0, " +
                                     std::to_string(spec_.episode_length) + "] (task.external.episode_length)");
          if (steps != nullptr) steps[i] = valid[i] ? static_cast<int32_t>(s) : 0;
        }
      } else if (steps != nullptr) {
        std::fill(steps, steps + count, 0);
      }
    } catch (py::error_already_set& e) {
      throw std::runtime_error("the Python function raised " + std::string(e.what()));
    } catch (const py::cast_error& e) {
      throw std::runtime_error(std::string("the function's results cannot be read: ") + e.what());
    }
  }

 private:
  std::shared_ptr<PythonFunction> function_;
  TaskSpec spec_;
  bool kept_thread_state_ = false;
  std::thread::id thread_;
};

// C++ strings as the argv of a program.
struct Argv {
  std::vector<std::string> args;
  std::vector<char*> pointers;
  explicit Argv(std::vector<std::string> a) : args(std::move(a)) {
    for (std::string& s : args) pointers.push_back(s.data());
    pointers.push_back(nullptr);
  }
  int argc() const { return static_cast<int>(args.size()); }
  char** argv() { return pointers.data(); }
};

// Runs a program without the GIL (the evaluators take it to call Python), then gives the
// interpreter back its own SIGINT and SIGTERM handlers, which the program's replace. Its
// ConfigError and OutputError reach Python as qdfleet.ConfigError and qdfleet.OutputError.
int run_program(const std::function<int(int, char**)>& body, std::vector<std::string> args) {
  // The signal handlers are the process's: one program at a time saves and restores them.
  static std::atomic<bool> running{false};
  if (running.exchange(true))
    throw ConfigError("another qdfleet.run or qdfleet.serve is running in this process: start one at a time (or "
                      "another process)");
  struct Done {
    ~Done() { running = false; }
  } done;
  Argv argv(std::move(args));
  struct Handlers {
    struct sigaction on_int {}, on_term {};
    Handlers() {
      sigaction(SIGINT, nullptr, &on_int);
      sigaction(SIGTERM, nullptr, &on_term);
    }
    ~Handlers() {
      sigaction(SIGINT, &on_int, nullptr);
      sigaction(SIGTERM, &on_term, nullptr);
    }
  } restore;
  py::gil_scoped_release release;
  return body(argv.argc(), argv.argv());
}

// The config file at `path` with its --set fragments overlaid, validated.
config::ExperimentConfig config_with(const std::string& path, const std::vector<std::string>& sets) {
  config::ExperimentConfig config = load_config(path);
  overlay_config(set_fragments(sets), config);
  validate_config(config);
  return config;
}

template <typename T>
py::array_t<T> array_of(const T* data, std::vector<py::ssize_t> shape) {
  py::array_t<T> a(shape);
  size_t n = 1;
  for (py::ssize_t s : shape) n *= static_cast<size_t>(s);
  if (n > 0) std::memcpy(a.mutable_data(), data, sizeof(T) * n);
  return a;
}

// A checkpoint's archive (rows in ascending cell order, as qd-archive export writes them)
// and what qd-archive info says of it.
py::dict checkpoint_arrays(const std::string& path) {
  const checkpoint::Checkpoint cp = read_checkpoint(path);
  const Experiment e = Experiment::resume(cp, config::ExperimentConfig());
  const Metrics m = compute_metrics(*e.archive, e.spec.qd_offset);
  const checkpoint::Archive& a = cp.archive();
  const int d = static_cast<int>(a.descriptor_dim()), g = static_cast<int>(a.genotype_dim());
  const int n = a.filled_cells_size();
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](int x, int y) { return a.filled_cells(x) < a.filled_cells(y); });
  std::vector<int64_t> cell(n);
  std::vector<double> fitness(n), descriptors(static_cast<size_t>(n) * d);
  std::vector<float> genotypes(static_cast<size_t>(n) * g);
  for (int r = 0; r < n; ++r) {
    const int i = order[r];
    cell[r] = a.filled_cells(i);
    fitness[r] = a.fitness(i);
    std::copy_n(a.descriptors().data() + static_cast<size_t>(i) * d, d, descriptors.data() + static_cast<size_t>(r) * d);
    std::copy_n(a.genotypes().data() + static_cast<size_t>(i) * g, g, genotypes.data() + static_cast<size_t>(r) * g);
  }
  py::dict out;
  out["cell"] = array_of(cell.data(), {n});
  out["fitness"] = array_of(fitness.data(), {n});
  out["descriptors"] = array_of(descriptors.data(), {n, d});
  out["genotypes"] = array_of(genotypes.data(), {n, g});
  out["centroids"] = array_of(a.centroids().data(), {static_cast<py::ssize_t>(a.cells()), d});
  out["experiment"] = cp.config().name();
  out["task"] = task_key(cp.config().task());
  out["cells"] = static_cast<int>(a.cells());
  out["epoch"] = cp.epoch();
  out["generation"] = cp.generation();
  out["evaluations"] = cp.evaluations();
  out["environment_steps"] = cp.environment_steps();
  out["quarantined"] = cp.quarantined();
  out["corrected_repeats"] = cp.corrected_repeats();
  out["filled"] = m.filled;
  out["coverage"] = m.coverage;
  out["qd_score"] = m.qd_score;
  out["max_fitness"] = m.max_fitness;
  out["qd_offset"] = e.spec.qd_offset;
  out["digest"] = archive_digest(cp);
  out["config"] = config_to_text(cp.config());
  return out;
}

}  // namespace

PYBIND11_MODULE(_qdfleet, m) {
  m.doc() = "qdfleet's native half; use the qdfleet package.";
  py::register_exception<ConfigError>(m, "ConfigError", PyExc_ValueError);
  py::register_exception<OutputError>(m, "OutputError", PyExc_OSError);

  m.def(
      "register_function",
      [](const std::string& key, py::object callable, bool takes_seeds) {
        auto function = std::shared_ptr<PythonFunction>(new PythonFunction{std::move(callable), takes_seeds});
        register_external_evaluator(key, [function](const TaskSpec& spec) -> std::unique_ptr<Evaluator> {
          return std::make_unique<PythonEvaluator>(function, spec);
        });
      },
      py::arg("key"), py::arg("callable"), py::arg("takes_seeds"),
      "Makes `callable` the evaluator of the external task `key` (name@version) in this process.");
  m.def("unregister_function", [](const std::string& key) { unregister_external_evaluator(key); }, py::arg("key"));
  m.def("load_plugin", [](const std::string& path) { load_task_plugin(path); }, py::arg("path"));
  m.def(
      "config_task_key",
      [](const std::string& path, const std::vector<std::string>& sets) {
        const config::ExperimentConfig config = config_with(path, sets);
        if (!config.task().has_external())
          throw ConfigError(path + ": task '" + config.task().name() +
                            "' is not external (task.external): qdfleet evaluates it itself");
        make_task_spec(config.task());
        return task_key(config.task());
      },
      py::arg("path"), py::arg("sets"), "The key of the external task of a config file with --set fragments.");
  m.def(
      "check_config_task",
      [](const std::string& path, const std::vector<std::string>& sets) {
        const config::ExperimentConfig config = config_with(path, sets);
        py::gil_scoped_release release;
        check_external_evaluator(config.task());
      },
      py::arg("path"), py::arg("sets"), "Evaluates 4 genotypes of the config's task with its registered function.");
  m.def(
      "run_program",
      [](std::vector<std::string> args) {
        std::string out_dir;
        const int code =
            run_program([&](int argc, char** argv) { return qd_run_program(argc, argv, &out_dir); }, std::move(args));
        return py::make_tuple(code, out_dir);
      },
      py::arg("args"), "qd-run with these arguments (args[0]: the program's name): (exit code, output directory).");
  m.def(
      "worker_program",
      [](std::vector<std::string> args) { return run_program(qd_worker_program, std::move(args)); },
      py::arg("args"), "qd-worker with these arguments (args[0]: the program's name): its exit code.");
  m.def(
      "time_evaluator",
      [](const std::string& path, int count, int calls) {
        const config::ExperimentConfig config = config_with(path, {});
        std::unique_ptr<Evaluator> evaluator = make_evaluator(config.task());
        const int g = evaluator->genotype_dim(), d = evaluator->descriptor_dim();
        const TaskSpec spec = make_task_spec(config.task());
        std::vector<float> genotypes(static_cast<size_t>(count) * g);
        for (size_t i = 0; i < genotypes.size(); ++i) genotypes[i] = spec.init_lower[static_cast<int>(i % g)];
        std::vector<int64_t> seeds(count, 1);
        std::vector<double> fitness(count), descriptors(static_cast<size_t>(count) * d);
        std::vector<uint8_t> valid(count);
        std::vector<int32_t> steps(count);
        py::gil_scoped_release release;
        const auto start = std::chrono::steady_clock::now();
        for (int c = 0; c < calls; ++c)
          evaluator->evaluate(genotypes.data(), count, seeds.data(), fitness.data(), descriptors.data(), valid.data(),
                              steps.data());
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      },
      py::arg("path"), py::arg("count"), py::arg("calls"),
      "Benchmarks: seconds for `calls` evaluations of `count` genotypes by the config's evaluator in this process.");
  m.def("read_checkpoint", &checkpoint_arrays, py::arg("path"),
        "A checkpoint's archive as numpy arrays, with its counters and metrics.");
  m.attr("TASK_ABI_VERSION") = QDFLEET_TASK_ABI_VERSION;
}
