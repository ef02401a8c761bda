#include "learner/toy_job.h"

#include <fmt/format.h>

#include <chrono>

#include "common/log.h"
#include "policy/model.h"
#include "policy/toy_task.h"

namespace fdp::learner {
namespace {

using Clock = std::chrono::steady_clock;

ToyJobRow train_one(const std::string& name, int64_t k, int64_t width, const ToyJobOptions& o,
                    const std::vector<double>& obs, const std::string& out) {
  auto log = log::get("learner");
  auto config = policy::toy::config(k, width);
  config.mutable_train()->mutable_optimizer()->set_total_steps(o.steps);
  config.mutable_train()->set_batch_size(o.batch);
  config.mutable_train()->set_seed(17);
  auto p = policy::Policy::from_config(config);
  ToyJobRow row{name, k, p.trained_model().parameter_count(), 0, 0, 0, {}};
  log->info("{}: K={} width={} ({} parameters), {} steps at batch {}", name, k, width,
            row.parameters, o.steps, o.batch);
  const auto start = Clock::now();
  double loss = 0;
  policy::toy::train(p, o.steps, o.batch, 123, [&](int64_t step, double l) {
    loss = 0.98 * loss + 0.02 * l;
    if (step % 250 == 0 || step == o.steps) {
      const double s = std::chrono::duration<double>(Clock::now() - start).count();
      log->info("{}: step {}/{} loss {:.4f} ({:.0f} steps/s, ETA {:.0f} s)", name, step, o.steps,
                loss, step / s, (o.steps - step) * s / step);
    }
  });
  row.train_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  const auto t0 = Clock::now();
  for (int i = 0; i < 20; ++i) p.act(policy::toy::observation(0.5, 1, config), i);
  row.act_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count() / 20;
  for (size_t i = 0; i < obs.size(); ++i) {
    policy::ActOptions act;
    act.steps = o.eval_steps;
    act.ddpm = o.ddpm;
    auto fitm = policy::toy::evaluate(p, obs[i], o.samples, 1000 + i, act);
    row.empirical.push_back(fitm.empirical);
    row.total_variation += fitm.total_variation / obs.size();
  }
  if (!out.empty()) {
    p.save(out);
    log->info("{}: checkpoint written to {}", name, out);
  }
  return row;
}

}  // namespace

ToyJobReport run_toy_job(const ToyJobOptions& o) {
  ToyJobReport r;
  r.observations = {0.1, 0.5, 0.9};
  for (double v : r.observations) {
    auto e = policy::toy::mode_probabilities(torch::tensor({v}, torch::kFloat32))[0];
    r.expected.push_back(
        {e[0].item<double>(), e[1].item<double>(), e[2].item<double>(), e[3].item<double>()});
  }
  r.rows.push_back(train_one("FDP", o.components, o.width, o, r.observations, o.out));
  if (o.baseline) {
    r.rows.push_back(train_one("DP", 1, policy::toy::matched_width(o.components, o.width), o,
                               r.observations, ""));
  }
  return r;
}

std::string format_report(const ToyJobReport& r) {
  std::string s =
      "Synthetic multimodal task: mode frequencies of sampled actions (expected first)\n";
  s += fmt::format("{:<6} {:>3} {:>9} {:>8} {:>8} {:>6}", "policy", "K", "params", "train s",
                   "act ms", "TV");
  for (double o : r.observations) s += fmt::format("  o={:<23}", o);
  s += "\n";
  s += fmt::format("{:<6} {:>3} {:>9} {:>8} {:>8} {:>6}", "truth", "", "", "", "", "");
  for (const auto& e : r.expected) s += fmt::format("  [{:.2f}]", fmt::join(e, " "));
  s += "\n";
  for (const auto& row : r.rows) {
    s += fmt::format("{:<6} {:>3} {:>9} {:>8.1f} {:>8.2f} {:>6.3f}", row.name, row.components,
                     row.parameters, row.train_seconds, row.act_ms, row.total_variation);
    for (const auto& e : row.empirical) s += fmt::format("  [{:.2f}]", fmt::join(e, " "));
    s += "\n";
  }
  s += "TV: total-variation distance to the true mixture, mean over the observations (lower is "
       "better).\n";
  return s;
}

}  // namespace fdp::learner
