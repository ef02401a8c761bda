#include "sim_worker/omp_env.h"

#include <unistd.h>

#include <cstdlib>

#include "common/log.h"

namespace fdp::sim {

void prefer_passive_openmp_wait(char** argv) {
  if (std::getenv("OMP_WAIT_POLICY")) return;
  setenv("OMP_WAIT_POLICY", "passive", 1);
  execv("/proc/self/exe", argv);
  // exec failed: carry on with the default policy.
  fdp::log::get("sim")->warn(
      "could not re-exec with OMP_WAIT_POLICY=passive; OpenMP threads will spin");
}

}  // namespace fdp::sim
