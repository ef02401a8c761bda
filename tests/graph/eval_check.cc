#include "tests/graph/eval_check.h"

#include <gtest/gtest.h>

#include <map>

#include "common/json.h"
#include "learner/sim_policy.h"
#include "policy/policy.h"
#include "report/eval_report.h"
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
  const auto remote =
      report::from_json(json::parse(json, "fdp_ctl eval report"), "fdp_ctl eval report");
  const auto local = sim::to_report(reference);
  CtlReportCheck c;
  EXPECT_EQ(remote.evaluator, "fdp_ctl eval");
  EXPECT_TRUE(remote.distributed.has_value());
  EXPECT_EQ(remote.tasks.size(), 1u);
  EXPECT_EQ(local.tasks.size(), 1u);
  if (remote.tasks.empty() || local.tasks.empty()) return c;
  std::map<uint64_t, report::Episode> by_seed;
  for (const auto& e : remote.tasks[0].detail) {
    ++c.episodes;
    EXPECT_TRUE(by_seed.emplace(e.seed, e).second)
        << "seed " << e.seed << " reported twice: " << json;
  }
  EXPECT_EQ(c.episodes, local.tasks[0].detail.size())
      << "each episode counted exactly once: " << json;
  for (const auto& e : local.tasks[0].detail) {
    auto it = by_seed.find(e.seed);
    if (it == by_seed.end()) {
      ADD_FAILURE() << "seed " << e.seed << " missing: " << json;
      continue;
    }
    EXPECT_EQ(it->second.success, e.success) << "seed " << e.seed;
    EXPECT_EQ(it->second.steps, e.steps) << "seed " << e.seed;
    c.rerun += it->second.rerun;
  }
  // The same schema whoever evaluated: the summaries agree too.
  EXPECT_EQ(remote.tasks[0].successes, local.tasks[0].successes);
  EXPECT_EQ(remote.tasks[0].episodes, local.tasks[0].episodes);
  EXPECT_DOUBLE_EQ(remote.tasks[0].mean_steps, local.tasks[0].mean_steps);
  return c;
}

}  // namespace fdp::testing
