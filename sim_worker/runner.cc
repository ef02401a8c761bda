#include "sim_worker/runner.h"

#include <chrono>
#include <cmath>
#include <deque>
#include <thread>

#include "common/error.h"
#include "sim_worker/task.h"

namespace fdp::sim {

void Policy::begin_act(const std::vector<const Observation*>&) {
  fail("policy {} does not act ahead (act_ahead() is {})", name(), act_ahead());
}

std::vector<Action> Policy::finish_act(int) {
  fail("policy {} does not act ahead (act_ahead() is {})", name(), act_ahead());
}

EpisodeResult run_episode(Env& env, Policy& policy, const EpisodeOptions& options,
                          EpisodeRecord* record) {
  const auto t0 = std::chrono::steady_clock::now();
  const Task& task = env.task();
  const int max_steps = options.max_steps > 0 ? options.max_steps : task.max_steps();
  Observation obs = env.reset(options.seed);
  policy.reset(task, options.seed);
  const int n_obs = std::max(1, policy.n_obs_steps());
  Renderer* renderer = options.renderer;
  if (policy.wants_images() && !renderer)
    fail("policy {} needs images but the episode of task {} has no renderer", policy.name(),
         task.name());
  const auto render = [&](Observation& o) {
    if (!renderer) return;
    renderer->render(env.data(), options.camera_id >= 0 ? options.camera_id : task.camera_id,
                     o.rgb);
    o.width = renderer->width();
    o.height = renderer->height();
  };
  render(obs);
  std::vector<uint8_t> frame;
  const auto film = [&] {
    if (!options.video || !options.video_frames) return;
    options.video->render(
        env.data(), options.video_camera_id >= 0 ? options.video_camera_id : task.camera_id, frame);
    options.video_frames->insert(options.video_frames->end(), frame.begin(), frame.end());
  };
  if (options.video_frames) options.video_frames->clear();
  film();
  std::deque<Observation> history(n_obs, obs);
  std::deque<Action> queue;
  if (record) {
    *record = EpisodeRecord();
    if (renderer) record->width = renderer->width(), record->height = renderer->height();
  }
  EpisodeResult res;
  res.task = task.name();
  res.task_id = task.task_id();
  res.seed = options.seed;
  int step = 0;
  const int ahead = policy.act_ahead();
  if (ahead < 0) fail("policy {}: act_ahead() is {}, must be >= 0", policy.name(), ahead);
  bool pending = false;  // a chunk begun (begin_act), not yet taken
  const auto observations = [&] {
    std::vector<const Observation*> h;
    for (const auto& o : history) h.push_back(&o);
    return h;
  };
  using Clock = std::chrono::steady_clock;
  auto step_start = Clock::now();
  while (step < max_steps) {
    if (queue.empty()) {
      const auto wait_start = Clock::now();
      auto chunk = pending ? policy.finish_act(ahead) : policy.act(observations());
      const double waited = std::chrono::duration<double>(Clock::now() - wait_start).count();
      (res.chunks == 0 ? res.first_act_wait_seconds : res.act_wait_seconds) += waited;
      ++res.chunks;
      pending = false;
      if (chunk.empty()) fail("policy {} returned an empty action chunk", policy.name());
      queue.assign(chunk.begin(), chunk.end());
    }
    // The next chunk begins while the last `ahead` actions of this one execute.
    if (ahead > 0 && !pending && static_cast<int>(queue.size()) == ahead &&
        step + ahead < max_steps) {
      policy.begin_act(observations());
      pending = true;
    }
    const Action a = queue.front();
    queue.pop_front();
    if (record) {
      record->obs.push_back(obs.low_dim);
      record->states.push_back(env.state());
      record->actions.push_back(a);
      record->images.insert(record->images.end(), obs.rgb.begin(), obs.rgb.end());
    }
    StepResult r = env.step(a);
    ++step;
    if (options.control_period_s > 0) {
      step_start += std::chrono::duration_cast<Clock::duration>(
          std::chrono::duration<double>(options.control_period_s));
      // Behind schedule (a wait for a chunk) the loop resumes its period from now.
      if (Clock::now() < step_start)
        std::this_thread::sleep_until(step_start);
      else
        step_start = Clock::now();
    }
    res.total_reward += r.reward;
    const bool stop = options.steps_after_success >= 0 && env.succeeded() &&
                      step - env.first_success_step() >= options.steps_after_success;
    if (record) {
      record->rewards.push_back(r.reward);
      record->dones.push_back(step >= max_steps || stop ? 1 : 0);
    }
    obs = std::move(r.obs);
    render(obs);
    film();
    history.pop_front();
    history.push_back(obs);
    if (stop) break;
  }
  res.tag = policy.episode_tag();
  res.success = env.succeeded();
  res.length = step;
  res.first_success_step = env.first_success_step();
  res.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

ReplayReport replay_episode(Env& env, const std::vector<std::vector<double>>& states,
                            const std::vector<Action>& actions) {
  ReplayReport rep;
  if (states.empty()) fail("replay of task {}: no states", env.task().name());
  if (states.size() != actions.size())
    fail("replay of task {}: {} states but {} actions", env.task().name(), states.size(),
         actions.size());
  env.reset(0);
  env.set_state(states[0]);
  for (size_t t = 0; t < actions.size(); ++t) {
    if (t > 0) {
      const auto s = env.state();
      double err = 0;
      bool equal = s.size() == states[t].size();
      for (size_t k = 0; k < s.size() && k < states[t].size(); ++k) {
        err = std::max(err, std::abs(s[k] - states[t][k]));
        equal = equal && s[k] == states[t][k];
      }
      rep.max_state_error = std::max(rep.max_state_error, err);
      if (!equal && rep.bitwise_equal) {
        rep.bitwise_equal = false;
        rep.first_mismatch_step = static_cast<int>(t);
      }
    }
    StepResult r = env.step(actions[t]);
    rep.success = rep.success || r.success;
    ++rep.steps;
  }
  return rep;
}

}  // namespace fdp::sim
