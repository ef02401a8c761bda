// Success of every scripted strategy of every task over seeds 0..49 (the bar: each
// strategy >= 90%), plus mean episode length to first success. Markdown on stdout.
#include <omp.h>

#include <cstdio>

#include "common/runtime_env.h"
#include "sim_worker/collect.h"
#include "sim_worker/omp_env.h"
#include "sim_worker/scripted.h"
#include "sim_worker/suite.h"

using namespace fdp::sim;

int main(int argc, char** argv) {
  fdp::runtime::prepare_process(argv, {});
  fdp::sim::prefer_passive_openmp_wait(argv);
  const int seeds_n = argc > 1 ? std::atoi(argv[1]) : 50;
  auto suite = load_suite();
  std::vector<uint64_t> seeds;
  for (int i = 0; i < seeds_n; ++i) seeds.push_back(i);
  std::printf(
      "| task | strategy | success | rate | mean steps to success |\n"
      "|---|---|---:|---:|---:|\n");
  int below = 0, total = 0;
  for (const auto& t : suite) {
    for (const auto& name : t->strategy_names()) {
      BatchOptions bo;
      auto results = run_episodes(
          t, [name] { return std::make_unique<ScriptedPolicy>(name); }, seeds, bo);
      int ok = 0;
      double len = 0;
      for (const auto& r : results)
        if (r.success) ++ok, len += r.first_success_step;
      const double rate = static_cast<double>(ok) / seeds_n;
      below += rate < 0.9;
      ++total;
      std::printf("| %s | %s | %d/%d | %.0f%% | %.1f |\n", t->name().c_str(), name.c_str(), ok,
                  seeds_n, 100 * rate, ok ? len / ok : 0.0);
      std::fflush(stdout);
    }
  }
  std::printf("\n%d tasks, %d strategies, %d below 90%%.\n", static_cast<int>(suite.size()), total,
              below);
  std::printf("MuJoCo warnings during the run: %d\n", mujoco_warning_count());
  return below == 0 ? 0 : 1;
}
