#include "sim_worker/collect.h"

#include <omp.h>

#include <chrono>
#include <map>
#include <mutex>

#include "common/error.h"
#include "common/log.h"
#include "data/provenance.h"
#include "sim_worker/scripted.h"
#include "sim_worker/task.h"

namespace fdp::sim {

std::vector<EpisodeResult> run_episodes(const std::shared_ptr<const Task>& task,
                                        const PolicyFactory& make_policy,
                                        const std::vector<uint64_t>& seeds,
                                        const BatchOptions& options,
                                        std::vector<EpisodeRecord>* records) {
  const int n = static_cast<int>(seeds.size());
  std::vector<EpisodeResult> results(n);
  if (records) records->assign(n, EpisodeRecord());
  const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  const int camera_id = task->camera(options.camera);
  std::mutex mu;
  std::exception_ptr error;
#pragma omp parallel num_threads(threads)
  {
    try {
      Env env(task);
      auto policy = make_policy();
      std::unique_ptr<Renderer> renderer;
      if (options.width > 0 && options.height > 0)
        renderer = std::make_unique<Renderer>(task->model(), options.width, options.height);
#pragma omp for schedule(dynamic, 1)
      for (int i = 0; i < n; ++i) {
        bool stop;
        {
          std::lock_guard<std::mutex> lock(mu);
          stop = error != nullptr;
        }
        if (stop) continue;
        try {
          EpisodeOptions eo;
          eo.seed = seeds[i];
          eo.steps_after_success = options.steps_after_success;
          eo.control_period_s = options.control_period_s;
          eo.renderer = renderer.get();
          eo.camera_id = camera_id;
          results[i] =
              run_episode(env, *policy, eo, options.record && records ? &(*records)[i] : nullptr);
          if (options.on_episode_done || options.on_result) {
            std::lock_guard<std::mutex> lock(mu);
            if (options.on_result) options.on_result(*policy, results[i]);
            if (options.on_episode_done) options.on_episode_done();
          }
        } catch (...) {
          std::lock_guard<std::mutex> lock(mu);
          if (!error) error = std::current_exception();
        }
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu);
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
  return results;
}

data::Demo to_demo(const Task& task, const EpisodeResult& result, const EpisodeRecord& rec) {
  data::Demo d;
  d.task = task.name();
  d.task_id = task.task_id();
  d.strategy = result.tag;
  d.seed = static_cast<int64_t>(result.seed);
  const size_t T = rec.actions.size();
  for (const auto& f : kObsLayout) {
    std::vector<double> v;
    v.reserve(T * f.size);
    for (const auto& o : rec.obs)
      v.insert(v.end(), o.begin() + f.offset, o.begin() + f.offset + f.size);
    d.obs.emplace_back(f.name,
                       data::Array::float64({T, static_cast<size_t>(f.size)}, std::move(v)));
  }
  if (!rec.images.empty())
    d.obs.emplace_back("agentview_image", data::Array::bytes({T, static_cast<size_t>(rec.height),
                                                              static_cast<size_t>(rec.width), 3},
                                                             rec.images));
  std::vector<double> acts;
  for (const auto& a : rec.actions) acts.insert(acts.end(), a.begin(), a.end());
  d.actions = data::Array::float64({T, static_cast<size_t>(kActionDim)}, std::move(acts));
  d.rewards = data::Array::float64({T}, rec.rewards);
  d.dones = data::Array::bytes({T}, rec.dones);
  const size_t S = rec.states.empty() ? 0 : rec.states[0].size();
  std::vector<double> st;
  st.reserve(T * S);
  for (const auto& s : rec.states) st.insert(st.end(), s.begin(), s.end());
  d.states = data::Array::float64({T, S}, std::move(st));
  return d;
}

CollectSummary collect(const std::shared_ptr<const Task>& task, const std::string& out,
                       const CollectOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  if (o.episodes <= 0)
    fail("collect {}: --episodes must be positive, got {}", task->name(), o.episodes);
  if (o.strategy != "mixed") task->strategy_index(o.strategy);  // validates the name
  auto log = fdp::log::get("sim");
  data::DatasetWriter writer(out, task->env_args_json());
  CollectSummary sum;
  std::map<std::string, int> per_strategy;
  const int threads = o.threads > 0 ? o.threads : omp_get_max_threads();
  const int max_attempts = o.keep_failures ? o.episodes : 2 * o.episodes + 20;
  uint64_t next_seed = o.seed;
  BatchOptions bo;
  bo.threads = threads;
  bo.width = o.width;
  bo.height = o.height;
  bo.camera = o.camera;
  bo.steps_after_success = o.steps_after_success;
  bo.record = true;
  const std::string strategy = o.strategy;
  const PolicyFactory factory = [strategy] { return std::make_unique<ScriptedPolicy>(strategy); };
  while (sum.demos < o.episodes && sum.attempts < max_attempts) {
    // Batches of >= 16 episodes: each batch creates one Env (and renderer) per thread.
    const int batch =
        std::min({std::max(threads * 8, 16), o.episodes - sum.demos, max_attempts - sum.attempts});
    std::vector<uint64_t> seeds;
    for (int i = 0; i < batch; ++i) seeds.push_back(next_seed++);
    std::vector<EpisodeRecord> records;
    auto results = run_episodes(task, factory, seeds, bo, &records);
    for (int i = 0; i < batch && sum.demos < o.episodes; ++i) {
      ++sum.attempts;
      if (!results[i].success) {
        ++sum.failures;
        log->debug("collect {}: seed {} ({}) failed", task->name(), results[i].seed,
                   results[i].tag);
        if (!o.keep_failures) continue;
      }
      writer.add(to_demo(*task, results[i], records[i]));
      ++sum.demos;
      sum.samples += results[i].length;
      per_strategy[results[i].tag]++;
      if (o.progress) o.progress(sum.demos, o.episodes);
    }
  }
  if (next_seed > data::kFirstEvalSeed && o.seed < data::kFirstEvalSeed + 1'000'000) {
    log->warn(
        "collect {}: seeds {}..{} reach the evaluation range (from {}): evaluations from the "
        "default seed will replay these demos' initial states (they warn when they do)",
        task->name(), o.seed, next_seed - 1, data::kFirstEvalSeed);
  }
  if (sum.demos < o.episodes)
    fail("collect {}: only {} of {} demos succeeded after {} attempts (strategy {})", task->name(),
         sum.demos, o.episodes, sum.attempts, o.strategy);
  writer.commit(o.valid_fraction, o.seed);
  sum.per_strategy.assign(per_strategy.begin(), per_strategy.end());
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (sum.failures > 0)
    log->info("collect {}: {} of {} episodes failed and were {}", task->name(), sum.failures,
              sum.attempts, o.keep_failures ? "kept" : "dropped");
  return sum;
}

}  // namespace fdp::sim
