#include "sim_worker/suite.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <map>

#include "common/error.h"
#include "common/paths.h"

#ifndef FDP_SOURCE_TASKS_DIR
#define FDP_SOURCE_TASKS_DIR "sim_worker/tasks"
#endif

namespace fdp::sim {
namespace fs = std::filesystem;

std::string default_tasks_dir() {
  return paths::data_dir("FDP_TASKS_DIR", "tasks", FDP_SOURCE_TASKS_DIR);
}

std::vector<std::shared_ptr<const Task>> load_suite(const std::string& dir) {
  if (!fs::is_directory(dir)) fail("task suite: {} is not a directory", dir);
  std::vector<std::string> specs;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".pbtxt") specs.push_back(e.path().string());
  std::sort(specs.begin(), specs.end());
  if (specs.empty()) fail("task suite: no *.pbtxt task specs in {}", dir);
  std::vector<std::shared_ptr<const Task>> tasks;
  std::map<int, std::string> ids;
  std::map<std::string, std::string> names;
  for (const auto& p : specs) {
    auto t = Task::load(p);
    if (auto it = ids.find(t->task_id()); it != ids.end())
      fail("task suite {}: task_id {} used by both {} and {}", dir, t->task_id(), it->second, p);
    if (auto it = names.find(t->name()); it != names.end())
      fail("task suite {}: task name '{}' used by both {} and {}", dir, t->name(), it->second, p);
    ids[t->task_id()] = p;
    names[t->name()] = p;
    tasks.push_back(t);
  }
  std::sort(tasks.begin(), tasks.end(),
            [](const auto& a, const auto& b) { return a->task_id() < b->task_id(); });
  return tasks;
}

std::shared_ptr<const Task> load_task(const std::string& name_or_path, const std::string& dir) {
  if (name_or_path.size() > 6 && name_or_path.compare(name_or_path.size() - 6, 6, ".pbtxt") == 0)
    return Task::load(name_or_path);
  const std::string path = dir + "/" + name_or_path + ".pbtxt";
  if (!fs::exists(path)) {
    std::string known;
    if (fs::is_directory(dir))
      for (const auto& e : fs::directory_iterator(dir))
        if (e.path().extension() == ".pbtxt") known += " " + e.path().stem().string();
    fail("no task '{}' in {} (known:{})", name_or_path, dir, known);
  }
  return Task::load(path);
}

std::shared_ptr<const Task> load_named_task(const std::string& name, const std::string& dir) {
  constexpr size_t kMaxName = 64;
  const bool plain = !name.empty() && name.size() <= kMaxName &&
                     std::all_of(name.begin(), name.end(), [](unsigned char c) {
                       return std::isalnum(c) || c == '-' || c == '_';
                     });
  if (!plain) {
    fail(
        "task name '{}' is not a task name (letters, digits, '-' and '_', at most {}): a "
        "worker loads only the specs in its tasks directory {}",
        name.substr(0, kMaxName), kMaxName, dir);
  }
  return load_task(name, dir);
}

}  // namespace fdp::sim
