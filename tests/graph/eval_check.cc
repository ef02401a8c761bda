#include "tests/graph/eval_check.h"

#include <gtest/gtest.h>

#include <map>
#include <regex>

#include "learner/sim_policy.h"
#include "policy/policy.h"
#include "sim_worker/suite.h"

namespace fdp::testing {

sim::EvalReport in_process_eval(const std::string& checkpoint, const std::string& task,
                                int episodes, uint64_t seed) {
  auto shared = std::make_shared<policy::Policy>(policy::Policy::load(checkpoint));
  sim::EvalOptions eo;
  eo.episodes = episodes;
  eo.seed = seed;
  eo.threads = 1;
  learner::render_for(*shared, eo);  // as fdp_learner eval renders them
  return sim::evaluate(
      {sim::load_task(task)},
      [&] {
        return std::make_unique<learner::InProcessPolicy>(shared, checkpoint, policy::ActOptions{});
      },
      eo);
}

CtlReportCheck expect_ctl_report_matches(const std::string& json,
                                         const sim::EvalReport& reference) {
  struct Episode {
    bool success = false, rerun = false;
    int steps = 0;
  };
  static const std::regex ep(
      R"re("index": (\d+), "seed": (\d+), "success": (true|false), "steps": (\d+), .*?"rerun": (true|false))re");
  std::map<uint64_t, Episode> remote;
  CtlReportCheck c;
  for (std::sregex_iterator it(json.begin(), json.end(), ep), end; it != end; ++it) {
    ++c.episodes;
    remote[std::stoull((*it)[2])] = {(*it)[3] == "true", (*it)[5] == "true", std::stoi((*it)[4])};
  }
  EXPECT_EQ(reference.tasks.size(), 1u);
  if (reference.tasks.empty()) return c;
  const auto& local = reference.tasks[0].episodes;
  EXPECT_EQ(c.episodes, local.size()) << "each episode counted exactly once: " << json;
  for (const auto& e : local) {
    auto it = remote.find(e.seed);
    if (it == remote.end()) {
      ADD_FAILURE() << "seed " << e.seed << " missing: " << json;
      continue;
    }
    EXPECT_EQ(it->second.success, e.success) << "seed " << e.seed;
    EXPECT_EQ(it->second.steps, e.success ? e.first_success_step : e.length) << "seed " << e.seed;
    c.rerun += it->second.rerun;
  }
  return c;
}

}  // namespace fdp::testing
