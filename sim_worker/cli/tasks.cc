#include "sim_worker/cli/commands.h"

#include <cstdio>
#include <string>
#include <vector>

#include "sim_worker/env.h"
#include "sim_worker/layout.h"
#include "sim_worker/renderer.h"
#include "sim_worker/suite.h"
#include "sim_worker/video.h"

namespace fdp::sim::cli {

int tasks(const std::string& dir, const std::string& sheet) {
  auto suite = load_suite(dir);
  if (!sheet.empty()) {
    // The initial state of every task (seed 0) from its own camera, one tile each.
    const int w = 224, h = 168;
    std::vector<uint8_t> frames, frame;
    std::vector<std::string> labels;
    for (const auto& t : suite) {
      Env env(t);
      env.reset(0);
      Renderer r(t->model(), w, h);
      r.render(env.data(), t->camera_id, frame);
      frames.insert(frames.end(), frame.begin(), frame.end());
      labels.push_back(std::to_string(t->task_id()) + " " + t->name());
    }
    write_labelled_sheet(sheet, frames, w, h, labels, 5);
  }
  std::printf("%d tasks in %s\n\n", static_cast<int>(suite.size()), dir.c_str());
  std::printf("%-4s %-22s %-6s %-40s %s\n", "id", "name", "steps", "strategies", "description");
  for (const auto& t : suite) {
    std::string strategies;
    for (const auto& s : t->strategy_names()) strategies += (strategies.empty() ? "" : ",") + s;
    std::printf("%-4d %-22s %-6d %-40s %s\n", t->task_id(), t->name().c_str(), t->max_steps(),
                strategies.c_str(), t->spec().description().c_str());
  }
  std::printf("\nobservation (%d doubles, same for every task, plus an integer task id):\n",
              kObsDim);
  for (const auto& f : kObsLayout)
    std::printf("  [%2d:%2d] %-10s %s\n", f.offset, f.offset + f.size, f.name, f.doc);
  std::printf(
      "\naction (%d doubles; the hand target moves at most %.3f m per step; %d x %.4f s "
      "per step):\n",
      kActionDim, kMaxMotionPerStep, kFrameSkip, kTimestep);
  for (int i = 0; i < kActionDim; ++i)
    std::printf("  [%d] %-9s [%6.2f, %5.2f] %s\n", i, kActionLayout[i].name, kActionLayout[i].lo,
                kActionLayout[i].hi, kActionLayout[i].doc);
  return 0;
}

}  // namespace fdp::sim::cli
