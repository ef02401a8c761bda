#pragma once
// `fdp_sim eval --policy router`: closed-loop evaluation with actions from the router service.
//
//   RouterEvalFlags flags;  add_router_eval_flags(*eval_cmd, flags);   // + transport flags
//   auto link = std::make_shared<RouterLink>(dds.make_participant("sim", "sim"));
//   auto run = evaluate_with_router(link, tasks, eval_options, flags.policy);
//   print_report(stdout, run.report);  print_router_stats(stdout, run.stats);
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "sim_worker/evaluate.h"
#include "sim_worker/remote/router_policy.h"

namespace fdp::sim::remote {

struct RouterEvalFlags {
  RouterPolicyOptions policy;
  int request_timeout_ms = 5000;
  int wait_router_ms = 10000;
  std::string images;  // WxH: render every observation and send the frames (image policies)
  RouterPolicyOptions resolved() const {
    RouterPolicyOptions o = policy;
    o.request_timeout = std::chrono::milliseconds(request_timeout_ms);
    o.wait_router = std::chrono::milliseconds(wait_router_ms);
    return o;
  }
};

inline void add_router_eval_flags(CLI::App& app, RouterEvalFlags& f) {
  app.add_option("--n-obs-steps", f.policy.n_obs_steps, "router policy: observations per request")
      ->check(CLI::PositiveNumber);
  app.add_option("--top-k", f.policy.top_k, "router policy: components to use (0: all)");
  app.add_option("--deadline-us", f.policy.deadline_us,
                 "router policy: router time budget per request (0: router default)");
  app.add_option("--request-timeout-ms", f.request_timeout_ms,
                 "router policy: wait this long for a reply before resending")
      ->check(CLI::PositiveNumber);
  app.add_option("--retries", f.policy.retries, "router policy: resends after a timeout")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--act-ahead", f.policy.act_ahead,
                 "router policy: ask for the next chunk when this many actions of the current "
                 "one remain, and skip that many of it (0: ask when none remain)")
      ->check(CLI::Range(0, 64));
  app.add_option("--images", f.images,
                 "router policy: render WxH RGB frames (the --camera's, default the task's) every "
                 "step and send them, for a policy that sees images (e.g. 48x48)");
  app.add_option("--wait-router-ms", f.wait_router_ms,
                 "router policy: wait this long for a router before the first request")
      ->check(CLI::NonNegativeNumber);
}

struct RouterEvalRun {
  EvalReport report;
  RouterStats stats;
  uint64_t published = 0;  // EpisodeResults written
};

// evaluate() with one RouterPolicy per evaluation thread (OpenMP; each thread builds its own
// policy through the factory, so no policy is shared between threads; they share `link`). Each
// finished episode is published as an EpisodeResult (policy "router", worker_id = the client id
// of the policy that ran it).
RouterEvalRun evaluate_with_router(const std::shared_ptr<RouterLink>& link,
                                   const std::vector<std::shared_ptr<const Task>>& tasks,
                                   EvalOptions options, const RouterPolicyOptions& policy);

// "router: N requests (R retries, D degraded, S late/duplicate replies ignored), round trip
// p50 X ms p90 Y ms".
void print_router_stats(std::FILE* out, const RouterStats& stats);

}  // namespace fdp::sim::remote
