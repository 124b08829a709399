// Task plugins: shared libraries implementing common/include/qdfleet/task.h, loaded with
// --plugin LIB. Each adds its task to the task table (family kPlugin), so the master's
// spec and the worker's evaluator come from the same library, checked the same way.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common/include/qdfleet/task.h"
#include "common/tasks/task_spec.h"
#include "proto/config.pb.h"

namespace qdfleet {

// Loads the library at `path` and registers its task. Throws ConfigError when the file is
// missing or not loadable, is not a qdfleet task plugin, was built for another ABI version,
// declares no name or version, or names a task the table already has. A library loaded
// before (the same file) is not loaded again. Libraries are never unloaded.
void load_task_plugin(const std::string& path);
void load_task_plugins(const std::vector<std::string>& paths);

// One task of a plugin, made from a config's parameters, destroyed with the object.
class PluginTask {
 public:
  // Throws ConfigError when config's task is not a loaded plugin's, or the plugin refuses
  // its parameters or declares an impossible shape.
  explicit PluginTask(const config::TaskConfig& config);
  ~PluginTask();
  PluginTask(const PluginTask&) = delete;
  PluginTask& operator=(const PluginTask&) = delete;

  const qdfleet_task_plugin& api() const { return *api_; }
  const void* handle() const { return task_; }
  const qdfleet_task_info& info() const { return *info_; }
  // "the task plugin 'name' (PATH)": how messages name it.
  const std::string& what() const { return what_; }

 private:
  const qdfleet_task_plugin* api_;
  std::string what_;
  void* task_ = nullptr;
  const qdfleet_task_info* info_ = nullptr;
};

// The spec of a plugin's task (its TaskRow::spec): shapes and bounds from task_info.
TaskSpec plugin_task_spec(const config::TaskConfig& config);

}  // namespace qdfleet
