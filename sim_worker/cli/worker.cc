#include "sim_worker/cli/commands.h"

#include <chrono>
#include <cstdio>

#include "common/signals.h"
#include "common/strings.h"
#include "sim_worker/remote/episode_worker.h"
#include "sim_worker/renderer.h"

namespace fdp::sim::cli {

int worker(WorkerArgs& a, const std::string& tasks_dir) {
  fdp::signals::block_termination_signals();  // before the middleware's threads exist
  fdp::sim::remote::EpisodeWorkerOptions wo;
  wo.policy = a.router.resolved();
  wo.tasks_dir = tasks_dir;
  parse_image_size(a.router.images, &wo.width, &wo.height);
  wo.camera = a.camera;
  fdp::sim::remote::EpisodeWorker worker(a.dds.make_participant("sim", "sim"), wo);
  std::printf("ready %s\n", worker.id().c_str());
  std::fflush(stdout);
  while (!fdp::signals::wait_for_termination(std::chrono::milliseconds(0)))
    worker.serve_for(std::chrono::milliseconds(100));
  return 0;
}

}  // namespace fdp::sim::cli
