#include <cstdio>

#include "common/strings.h"
#include "learner/cli/commands.h"
#include "learner/dataset_batches.h"
#include "learner/sim_policy.h"
#include "sim_worker/suite.h"

namespace fdp::learner::cli {

int eval_offline(const EvalOfflineArgs& a) {
  const auto r = evaluate_offline(a.checkpoint, split_files(a.data), a.windows, 0);
  std::printf("%zu windows: action MSE %.5f over the chunk, %.5f over the executed steps\n",
              r.windows, r.mse_chunk, r.mse_executed);
  return 0;
}

int eval(EvalArgs& a) {
  std::vector<std::shared_ptr<const sim::Task>> tasks;
  if (a.task == "all") {
    tasks = sim::load_suite();
  } else {
    for (const auto& t : split_list(a.task)) tasks.push_back(sim::load_task(t));
  }
  a.act.ddpm = a.sampler == "ddpm";
  parse_image_size(a.film_size, &a.film.width, &a.film.height);
  const auto report = evaluate_checkpoint(a.checkpoint, tasks, a.options, a.act, a.trace,
                                          split_list(a.trained_on), a.film);
  sim::print_report(stdout, report);
  if (!a.json.empty()) sim::write_report_json(a.json, report);
  return 0;
}

}  // namespace fdp::learner::cli
