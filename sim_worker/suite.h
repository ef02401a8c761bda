#pragma once
// The task suite: every `<name>.pbtxt` in a tasks directory (default: $FDP_TASKS_DIR, else the
// source tree's sim_worker/tasks). Adding a task = adding a spec and its MJCF there.
#include <memory>
#include <string>
#include <vector>

#include "sim_worker/task.h"

namespace fdp::sim {

std::string default_tasks_dir();

// All tasks of the directory, sorted by task id; task ids and names must be unique.
std::vector<std::shared_ptr<const Task>> load_suite(const std::string& dir = default_tasks_dir());

// A task by name (looked up as <dir>/<name>.pbtxt) or by a path ending in .pbtxt.
std::shared_ptr<const Task> load_task(const std::string& name_or_path,
                                      const std::string& dir = default_tasks_dir());

// A task by name only, for names that come from the network (an EpisodeRequest): letters,
// digits, '-' and '_', at most 64 characters, so a peer can make a worker load only the specs
// of its own tasks directory, never a path of its choosing.
std::shared_ptr<const Task> load_named_task(const std::string& name,
                                            const std::string& dir = default_tasks_dir());

}  // namespace fdp::sim
