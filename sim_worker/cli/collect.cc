#include "sim_worker/cli/commands.h"

#include <cstdio>
#include <filesystem>
#include <memory>
#include <vector>

#include "common/progress.h"
#include "common/strings.h"
#include "sim_worker/collect.h"
#include "sim_worker/renderer.h"
#include "sim_worker/suite.h"

namespace fdp::sim::cli {

int collect(const CollectArgs& a, const std::string& tasks_dir) {
  // --task all: one file per task, <out>/<task>.hdf5 (out is a directory).
  std::vector<std::shared_ptr<const Task>> tasks;
  if (a.task == "all") {
    tasks = load_suite(tasks_dir);
    std::filesystem::create_directories(a.out);
  } else {
    tasks.push_back(load_task(a.task, tasks_dir));
  }
  for (const auto& task : tasks) {
    const std::string path = a.task == "all" ? a.out + "/" + task->name() + ".hdf5" : a.out;
    CollectOptions o;
    o.episodes = a.episodes;
    o.seed = a.seed;
    o.strategy = a.strategy;
    o.threads = a.threads;
    o.steps_after_success = a.steps_after_success;
    o.keep_failures = a.keep_failures;
    o.valid_fraction = a.valid_fraction;
    o.camera = a.camera;
    parse_image_size(a.images, &o.width, &o.height);
    fdp::Progress bar("collect " + task->name(), a.episodes);
    o.progress = [&bar](int d, int) { bar.update(d, "demos"); };
    auto s = sim::collect(task, path, o);
    std::printf("%s: %d demos (%ld samples) in %.1f s, %d of %d episodes failed%s -> %s\n",
                task->name().c_str(), s.demos, s.samples, s.seconds, s.failures, s.attempts,
                a.keep_failures ? " (kept)" : " (dropped)", path.c_str());
    for (const auto& kv : s.per_strategy)
      std::printf("  strategy %-16s %d demos\n", kv.first.c_str(), kv.second);
  }
  return 0;
}

}  // namespace fdp::sim::cli
