#include "sim_worker/remote/router_eval.h"

#include <string>

#include "common/error.h"
#include "common/log.h"
#include "sim_worker/task.h"

namespace fdp::sim::remote {

RouterEvalRun evaluate_with_router(const std::shared_ptr<RouterLink>& link,
                                   const std::vector<std::shared_ptr<const Task>>& tasks,
                                   EvalOptions options, const RouterPolicyOptions& policy) {
  FDP_ASSERT(link, "evaluate_with_router needs a RouterLink");
  RouterEvalRun run;
  options.policy_name = "router";
  if (options.policy_detail.empty())
    options.policy_detail = fmt::format("router on {}, top_k {}, n_obs_steps {}", link->where(),
                                        policy.top_k, policy.n_obs_steps);
  // Before the first episode, so that a missing router fails fast and once.
  link->wait_for_router(policy.wait_router);
  const uint64_t first_seed = options.seed;
  auto user_callback = options.on_episode;
  // Called serialised by run_episodes (under its mutex).
  options.on_episode = [&](const Policy& p, const EpisodeResult& r) {
    const auto* rp = dynamic_cast<const RouterPolicy*>(&p);
    FDP_ASSERT(rp, "evaluate_with_router: policy {} is not a RouterPolicy", p.name());
    transport::EpisodeResult m;
    m.worker_id = rp->client_id();
    m.episode_index = r.seed - first_seed;
    m.task_id = static_cast<uint32_t>(r.task_id);
    m.task_name = r.task;
    m.seed = r.seed;
    m.success = r.success;
    m.steps = static_cast<uint32_t>(r.success ? r.first_success_step : r.length);
    m.total_reward = static_cast<float>(r.total_reward);
    m.duration_s = static_cast<float>(r.wall_seconds);
    m.policy = "router";
    link->publish(m);
    ++run.published;
    if (user_callback) user_callback(p, r);
  };
  const PolicyFactory factory = [link, policy] {
    return std::make_unique<RouterPolicy>(link, policy);
  };
  run.report = evaluate(tasks, factory, options);
  run.stats = link->stats();  // every policy is gone (run_episodes destroys them per task)
  return run;
}

void print_router_stats(std::FILE* out, const RouterStats& s) {
  std::fprintf(
      out,
      "router: %llu requests (%llu retries, %llu degraded, %llu late/duplicate replies "
      "ignored), round trip p50 %.2f ms p90 %.2f ms\n",
      static_cast<unsigned long long>(s.requests), static_cast<unsigned long long>(s.retries),
      static_cast<unsigned long long>(s.degraded), static_cast<unsigned long long>(s.stale),
      s.latency_percentile(0.5) / 1000.0, s.latency_percentile(0.9) / 1000.0);
}

}  // namespace fdp::sim::remote
