#include "common/tasks/task_plugin.h"

#include <dlfcn.h>
#include <sys/stat.h>

#include <cmath>
#include <map>
#include <mutex>

#include "common/config_error.h"
#include "common/tasks/task_table.h"

namespace qdfleet {

namespace {

struct LoadedPlugin {
  std::string path;
  const qdfleet_task_plugin* api;
};

// By task name, and the files loaded (by device and inode, so two paths to one file count
// once). Written at start-up, read by every evaluation thread.
struct Loaded {
  std::mutex mutex;
  std::map<std::string, LoadedPlugin> by_task;
  std::map<std::pair<dev_t, ino_t>, std::string> files;
};

Loaded& loaded() {
  static Loaded plugins;
  return plugins;
}

const LoadedPlugin& find_loaded(const std::string& task) {
  Loaded& plugins = loaded();
  std::lock_guard<std::mutex> lock(plugins.mutex);
  const auto it = plugins.by_task.find(task);
  if (it == plugins.by_task.end()) throw ConfigError("task '" + task + "' is not a loaded plugin's");
  return it->second;  // std::map nodes stay put
}

bool empty_text(const char* s) { return s == nullptr || *s == '\0'; }

// A plugin's text for an error, never unterminated or empty.
std::string plugin_error(const char* buffer, size_t size) {
  std::string text(buffer, strnlen(buffer, size));
  return text.empty() ? "no reason given" : text;
}

}  // namespace

void load_task_plugin(const std::string& path) {
  const std::string what = "--plugin " + path;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw ConfigError(what + ": no such file");
  Loaded& plugins = loaded();
  {
    std::lock_guard<std::mutex> lock(plugins.mutex);
    if (plugins.files.count({st.st_dev, st.st_ino}) > 0) return;
  }
  // A path without a slash would make dlopen search the library path instead of the file.
  const std::string file = path.find('/') == std::string::npos ? "./" + path : path;
  void* library = ::dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (library == nullptr) {
    const char* reason = ::dlerror();
    throw ConfigError(what + ": cannot load it as a shared library (" + (reason ? reason : "unknown reason") + ")");
  }
  using Entry = const qdfleet_task_plugin* (*)();
  const auto entry = reinterpret_cast<Entry>(::dlsym(library, QDFLEET_TASK_PLUGIN_ENTRY));
  if (entry == nullptr)
    throw ConfigError(what + ": not a qdfleet task plugin (it exports no " QDFLEET_TASK_PLUGIN_ENTRY
                      "; see common/include/qdfleet/task.h)");
  const qdfleet_task_plugin* api = entry();
  if (api == nullptr) throw ConfigError(what + ": " QDFLEET_TASK_PLUGIN_ENTRY "() returned NULL");
  if (api->abi_version != QDFLEET_TASK_ABI_VERSION)
    throw ConfigError(what + ": built for task plugin ABI version " + std::to_string(api->abi_version) +
                      ", this program speaks version " + std::to_string(QDFLEET_TASK_ABI_VERSION) +
                      ": rebuild the plugin against this qdfleet's qdfleet/task.h");
  if (empty_text(api->name) || empty_text(api->version))
    throw ConfigError(what + ": the plugin declares no task name or no version");
  if (api->create_task == nullptr || api->destroy_task == nullptr || api->task_info == nullptr ||
      api->create_evaluator == nullptr || api->destroy_evaluator == nullptr || api->evaluate == nullptr)
    throw ConfigError(what + ": the plugin leaves one of its functions NULL");
  TaskRow row{api->name, TaskFamily::kPlugin, plugin_task_spec, api->version};
  add_plugin_task_row(row);  // throws when the name is taken
  std::lock_guard<std::mutex> lock(plugins.mutex);
  plugins.files[{st.st_dev, st.st_ino}] = path;
  plugins.by_task[api->name] = LoadedPlugin{path, api};
}

void load_task_plugins(const std::vector<std::string>& paths) {
  for (const std::string& path : paths) load_task_plugin(path);
}

PluginTask::PluginTask(const config::TaskConfig& config) {
  const LoadedPlugin& plugin = find_loaded(config.name());
  api_ = plugin.api;
  what_ = "the task plugin '" + config.name() + "' (" + plugin.path + ")";
  if (config.has_arm() || config.has_robot() || config.has_function())
    throw ConfigError("task." + std::string(config.has_arm() ? "arm" : config.has_robot() ? "robot" : "function") +
                      ": options of a built-in task; '" + config.name() + "' takes task.plugin");
  char error[1024] = {};
  task_ = api_->create_task(config.plugin().parameters().c_str(), error, sizeof error);
  if (task_ == nullptr)
    throw ConfigError(what_ + " refuses task.plugin.parameters \"" + config.plugin().parameters() +
                      "\": " + plugin_error(error, sizeof error));
  info_ = api_->task_info(task_);
  const auto bad = [&](const std::string& rule) {
    api_->destroy_task(task_);
    return ConfigError(what_ + " declares an impossible task: " + rule);
  };
  if (info_ == nullptr) throw bad("task_info() returned NULL");
  const qdfleet_task_info& t = *info_;
  if (t.genotype_dim <= 0) throw bad("genotype_dim " + std::to_string(t.genotype_dim) + " (must be > 0)");
  if (t.descriptor_dim <= 0) throw bad("descriptor_dim " + std::to_string(t.descriptor_dim) + " (must be > 0)");
  if (t.descriptor_lower == nullptr || t.descriptor_upper == nullptr) throw bad("no descriptor bounds");
  for (int k = 0; k < t.descriptor_dim; ++k)
    if (!std::isfinite(t.descriptor_lower[k]) || !std::isfinite(t.descriptor_upper[k]) ||
        !(t.descriptor_lower[k] < t.descriptor_upper[k]))
      throw bad("descriptor bounds [" + std::to_string(t.descriptor_lower[k]) + ", " +
                std::to_string(t.descriptor_upper[k]) + "] in dimension " + std::to_string(k) +
                " (finite, lower < upper)");
  if ((t.init_lower == nullptr) != (t.init_upper == nullptr)) throw bad("only one of init_lower, init_upper");
  for (int j = 0; j < t.genotype_dim; ++j) {
    const float lo = t.genotype_lower ? t.genotype_lower[j] : -INFINITY;
    const float hi = t.genotype_upper ? t.genotype_upper[j] : INFINITY;
    const float init_lo = t.init_lower ? t.init_lower[j] : lo;
    const float init_hi = t.init_upper ? t.init_upper[j] : hi;
    if (std::isnan(lo) || std::isnan(hi) || !(lo < hi))
      throw bad("genotype bounds [" + std::to_string(lo) + ", " + std::to_string(hi) + "] of gene " +
                std::to_string(j) + " (lower < upper)");
    if (!std::isfinite(init_lo) || !std::isfinite(init_hi) || !(init_lo <= init_hi) || init_lo < lo || init_hi > hi)
      throw bad("initial genotype range [" + std::to_string(init_lo) + ", " + std::to_string(init_hi) + "] of gene " +
                std::to_string(j) + " (finite, within the genotype bounds; give init_lower and init_upper "
                "when the genotype is unbounded)");
  }
  if (!std::isfinite(t.qd_offset)) throw bad("qd_offset is not finite");
  if (t.episode_length < 0) throw bad("episode_length " + std::to_string(t.episode_length) + " (must be >= 0)");
}

PluginTask::~PluginTask() { api_->destroy_task(task_); }

TaskSpec plugin_task_spec(const config::TaskConfig& config) {
  const PluginTask task(config);
  const qdfleet_task_info& t = task.info();
  TaskSpec spec;
  spec.name = config.name();
  spec.genotype_dim = t.genotype_dim;
  const int n = t.genotype_dim;
  spec.genotype_lower = t.genotype_lower ? Eigen::Map<const Eigen::VectorXf>(t.genotype_lower, n).eval()
                                         : Eigen::VectorXf::Constant(n, -INFINITY);
  spec.genotype_upper = t.genotype_upper ? Eigen::Map<const Eigen::VectorXf>(t.genotype_upper, n).eval()
                                         : Eigen::VectorXf::Constant(n, INFINITY);
  spec.init_lower = t.init_lower ? Eigen::Map<const Eigen::VectorXf>(t.init_lower, n).eval() : spec.genotype_lower;
  spec.init_upper = t.init_upper ? Eigen::Map<const Eigen::VectorXf>(t.init_upper, n).eval() : spec.genotype_upper;
  spec.descriptor_dim = t.descriptor_dim;
  spec.descriptor_lower = Eigen::Map<const Eigen::VectorXd>(t.descriptor_lower, t.descriptor_dim);
  spec.descriptor_upper = Eigen::Map<const Eigen::VectorXd>(t.descriptor_upper, t.descriptor_dim);
  spec.qd_offset = t.qd_offset;
  spec.episode_length = t.episode_length;
  return spec;
}

}  // namespace qdfleet
