#pragma once
// The synthetic multimodal job (policy/toy_task.h): train an FDP and a DP baseline, sample
// from both, and report how well each reproduces the known mode mixture.
#include <cstdint>
#include <string>
#include <vector>

namespace fdp::learner {

struct ToyJobOptions {
  int64_t components = 4;
  int64_t width = 64;  // per component; the DP baseline gets the same total budget
  int64_t steps = 1500;
  int64_t batch = 256;
  int64_t samples = 500;  // per evaluated observation
  bool baseline = true;
  int64_t eval_steps = 0;  // denoising steps at evaluation (0: the config's 10 DDIM steps)
  bool ddpm = false;       // evaluate with DDPM instead of DDIM
  std::string out;         // checkpoint path for the FDP ('' = none)
};

struct ToyJobRow {
  std::string name;
  int64_t components, parameters;
  double train_seconds, act_ms, total_variation;
  std::vector<std::vector<double>> empirical;  // per evaluated o
};

struct ToyJobReport {
  std::vector<double> observations;
  std::vector<std::vector<double>> expected;
  std::vector<ToyJobRow> rows;
};

ToyJobReport run_toy_job(const ToyJobOptions& options);
std::string format_report(const ToyJobReport& report);

}  // namespace fdp::learner
