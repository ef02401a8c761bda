#include <cstdio>

#include "learner/cli/commands.h"

namespace fdp::learner::cli {

int toy(ToyArgs& a) {
  a.job.baseline = !a.no_baseline;
  a.job.ddpm = a.sampler == "ddpm";
  std::fputs(format_report(run_toy_job(a.job)).c_str(), stdout);
  return 0;
}

}  // namespace fdp::learner::cli
