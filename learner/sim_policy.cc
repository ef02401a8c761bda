#include "learner/sim_policy.h"

#include "learner/plots.h"

#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>

#include "common/error.h"
#include "common/log.h"
#include "common/stats.h"
#include "data/provenance.h"

namespace fdp::learner {

InProcessPolicy::InProcessPolicy(std::shared_ptr<policy::Policy> policy, std::string name,
                                 policy::ActOptions options)
    : policy_(std::move(policy)), name_(std::move(name)), options_(std::move(options)) {
  if (policy_->config().obs_dim() != sim::kObsDim) {
    fail("policy {} observes {} values per step, the task suite provides {}", name_,
         policy_->config().obs_dim(), sim::kObsDim);
  }
  if (policy_->config().action_dim() != sim::kActionDim) {
    fail("policy {} acts in {} dimensions, the task suite takes {}", name_,
         policy_->config().action_dim(), sim::kActionDim);
  }
}

void InProcessPolicy::reset(const sim::Task& task, uint64_t seed) {
  task_ = task.name();
  seed_ = seed;
  calls_ = 0;
}

std::vector<sim::Action> InProcessPolicy::act(const std::vector<const sim::Observation*>& history) {
  const int64_t to = static_cast<int64_t>(history.size());
  policy::Observation obs;
  obs.low_dim = torch::empty({1, to, sim::kObsDim});
  for (int64_t t = 0; t < to; ++t) {
    for (int64_t d = 0; d < sim::kObsDim; ++d)
      obs.low_dim[0][t][d] = static_cast<float>(history[t]->low_dim[d]);
  }
  if (policy_->config().encoder().low_dim().num_tasks() > 0) {
    obs.task_id = torch::full({1}, history.back()->task_id, torch::kInt64);
  }
  if (wants_images()) {
    const auto& im = policy_->config().encoder().image();
    auto frames = torch::empty({1, to, im.height(), im.width(), 3}, torch::kUInt8);
    for (int64_t t = 0; t < to; ++t) {
      const auto& o = *history[t];
      if (o.width != im.width() || o.height != im.height() ||
          o.rgb.size() != size_t(o.width) * o.height * 3) {
        fail("policy {} sees {}x{} RGB frames; observation {} of step {} has {}x{} ({} bytes)",
             name_, im.width(), im.height(), t, o.step, o.width, o.height, o.rgb.size());
      }
      std::copy(o.rgb.begin(), o.rgb.end(), frames[0][t].data_ptr<uint8_t>());
    }
    obs.image = frames.permute({0, 1, 4, 2, 3});
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto r = policy_->act(obs, sim::action_request_seed(seed_, calls_++), options_);
  if (on_latency)
    on_latency(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  if (on_weights) {
    auto w = r.weights[0].to(torch::kDouble).contiguous();
    on_weights(history.back()->step,
               std::vector<double>(w.data_ptr<double>(), w.data_ptr<double>() + w.numel()));
  }
  auto exec = r.executed[0];
  std::vector<sim::Action> out(exec.size(0));
  for (int64_t i = 0; i < exec.size(0); ++i) {
    for (int64_t d = 0; d < sim::kActionDim; ++d) out[i][d] = exec[i][d].item<double>();
  }
  if (on_act) on_act(*history.back(), out);
  return out;
}

void render_for(const policy::Policy& policy, sim::EvalOptions& options) {
  if (!policy.config().encoder().has_image()) return;
  const auto& im = policy.config().encoder().image();
  if (options.width <= 0) options.width = im.width(), options.height = im.height();
  if (options.camera.empty()) options.camera = im.camera();
}

sim::EvalReport evaluate_checkpoint(const std::string& checkpoint,
                                    const std::vector<std::shared_ptr<const sim::Task>>& tasks,
                                    sim::EvalOptions options, const policy::ActOptions& act,
                                    bool trace, const std::vector<std::string>& trained_on,
                                    const sim::VideoRequest& film) {
  options.evaluator = "fdp_learner eval";
  options.policy_name = "checkpoint";
  options.policy_detail = fmt::format("{}{}{}", checkpoint, act.ddpm ? ", DDPM" : "",
                                      act.steps > 0 ? fmt::format(", {} steps", act.steps) : "");
  options.threads = 1;  // LibTorch has its own threads
  options.show_progress = true;
  auto shared =
      std::make_shared<policy::Policy>(policy::Policy::load(checkpoint, {.training_state = false}));
  if (shared->config().encoder().has_image()) {
    render_for(*shared, options);
    options.policy_detail += fmt::format(", {}x{} frames", options.width, options.height);
    log::get("learner")->info("{} sees images: rendering {}x{} frames from camera '{}'", checkpoint,
                              options.width, options.height,
                              options.camera.empty() ? "(the task's)" : options.camera);
  }
  options.trained_on = data::TrainingSeeds::of_proto(shared->training_demos(), checkpoint);
  if (!trained_on.empty()) options.trained_on.merge(data::TrainingSeeds::of_files(trained_on));
  std::mutex mu;
  RecentSamples latency(1 << 20);
  std::map<std::string, std::pair<std::vector<double>, int64_t>> weight_sums;  // task: sum, calls
  // --trace: the first episode's requests (one thread runs the episodes in seed order).
  bool tracing = trace;
  auto trace_act = [&](const sim::Observation& o, const std::vector<sim::Action>& a) {
    std::lock_guard<std::mutex> lock(mu);
    if (!tracing) return;
    const auto& v = o.low_dim;
    std::printf(
        "trace t=%3d task %d hand %6.3f %6.3f %6.3f grip %.3f obj0 %6.3f %6.3f %6.3f goal %6.3f "
        "%6.3f %6.3f | a0 %6.3f %6.3f %6.3f %5.2f .. a%zu %6.3f %6.3f %6.3f %5.2f\n",
        o.step, o.task_id, v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[18], v[19], v[20],
        a.front()[0], a.front()[1], a.front()[2], a.front()[3], a.size() - 1, a.back()[0],
        a.back()[1], a.back()[2], a.back()[3]);
  };
  options.on_episode = [&](const sim::Policy&, const sim::EpisodeResult&) {
    std::lock_guard<std::mutex> lock(mu);
    tracing = false;
  };
  auto report = sim::evaluate(
      tasks,
      [&] {
        auto p = std::make_unique<InProcessPolicy>(shared, checkpoint, act);
        p->on_latency = [&](double s) {
          std::lock_guard<std::mutex> lock(mu);
          latency.add(s);
        };
        p->on_weights = [&, policy = p.get()](int, const std::vector<double>& w) {
          std::lock_guard<std::mutex> lock(mu);
          auto& [sum, calls] = weight_sums[policy->task()];
          sum.resize(std::max(sum.size(), w.size()), 0.0);
          for (size_t i = 0; i < w.size(); ++i) sum[i] += w[i];
          ++calls;
        };
        if (trace) p->on_act = trace_act;
        return p;
      },
      options);
  report.metrics = {{"act_calls", double(latency.count())},
                    {"act_ms_p50", 1e3 * latency.percentile(0.5)},
                    {"act_ms_p90", 1e3 * latency.percentile(0.9)}};
  for (const auto& t : report.tasks) {  // in the evaluation's task order
    auto it = weight_sums.find(t.task);
    if (it == weight_sums.end()) continue;
    const auto& [sum, calls] = it->second;
    for (size_t i = 0; i < sum.size(); ++i) {
      report.metrics.emplace_back(fmt::format("router_weight.{}.{}", t.task, i),
                                  sum[i] / double(calls));
    }
  }
  std::printf("act(): %zu calls, p50 %.2f ms, p90 %.2f ms\n", latency.count(),
              1e3 * latency.percentile(0.5), 1e3 * latency.percentile(0.9));
  if (film.wanted()) {
    const auto r = sim::record_episode(
        tasks.front(), [&] { return std::make_unique<InProcessPolicy>(shared, checkpoint, act); },
        options, film);
    log::get("learner")->info(
        "filmed {} seed {} ({} steps, {}) -> {}{}{}", r.task, r.seed, r.length,
        r.success ? fmt::format("success at step {}", r.first_success_step) : "failure", film.video,
        film.video.empty() || film.sheet.empty() ? "" : ", ", film.sheet);
  }
  return report;
}

void write_router_weights_plot(const std::string& checkpoint,
                               const std::shared_ptr<const sim::Task>& task, uint64_t seed,
                               const std::string& png) {
  auto policy =
      std::make_shared<policy::Policy>(policy::Policy::load(checkpoint, {.training_state = false}));
  learner::plot::LineChart chart;
  for (int64_t i = 0; i < policy->num_components(); ++i)
    chart.series.push_back({fmt::format("component {}", i), {}, {}});
  sim::EvalOptions o;
  o.episodes = 1;
  o.seed = seed;
  o.threads = 1;
  o.policy_name = "checkpoint";
  auto report = sim::evaluate(
      {task},
      [&] {
        auto p =
            std::make_unique<learner::InProcessPolicy>(policy, checkpoint, policy::ActOptions{});
        p->on_weights = [&](int step, const std::vector<double>& w) {
          for (size_t i = 0; i < w.size() && i < chart.series.size(); ++i) {
            chart.series[i].x.push_back(step);
            chart.series[i].y.push_back(w[i]);
          }
        };
        return p;
      },
      o);
  const auto& e = report.tasks.at(0).episodes.at(0);
  chart.title = fmt::format("router weights, {} seed {} ({}, {} steps)", task->name(), seed,
                            e.success ? "success" : "failure", e.length);
  chart.x_label = "environment step";
  chart.y_label = "weight";
  learner::plot::write_line_chart(png, chart);
}

}  // namespace fdp::learner
