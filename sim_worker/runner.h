#pragma once
// The episode runner: drives an Env with a Policy (observation history in, action chunks out),
// optionally rendering images and recording everything a dataset or a replay needs.
#include <cstdint>
#include <string>
#include <vector>

#include "sim_worker/env.h"
#include "sim_worker/policy.h"
#include "sim_worker/renderer.h"

namespace fdp::sim {

struct EpisodeOptions {
  uint64_t seed = 0;
  int max_steps = 0;             // 0: the task's max_steps
  int steps_after_success = -1;  // stop this many steps after the first success (-1: never)
  Renderer* renderer = nullptr;  // render every observation (images recorded / given to policy)
  int camera_id = -1;            // camera to render (-1: the task's camera)
  // A person's view, apart from what the policy sees: every state (the first and the one after
  // each step) rendered by `video` from `video_camera_id` (-1: the task's) into `video_frames`.
  Renderer* video = nullptr;
  int video_camera_id = -1;
  std::vector<uint8_t>* video_frames = nullptr;
  // Paces the loop as a robot's controller runs: each step takes at least this long (the
  // remainder slept), so a policy that acts ahead (Policy::act_ahead) computes its next chunk
  // while the current one executes. 0: as fast as the simulation goes.
  double control_period_s = 0;
};

struct EpisodeResult {
  std::string task;
  int task_id = 0;
  uint64_t seed = 0;
  std::string tag;  // Policy::episode_tag() (the scripted strategy)
  bool success = false;
  int length = 0;               // steps executed
  int first_success_step = -1;  // 1-based step at which the predicate first held
  double total_reward = 0;      // sum of the step rewards
  double wall_seconds = 0;
  // Chunks the policy returned, and the time the loop stood waiting for them (in act or
  // finish_act): for the first chunk (nothing to execute meanwhile), and for all later ones.
  int chunks = 0;
  double first_act_wait_seconds = 0, act_wait_seconds = 0;
};

// Everything recorded for one episode; row t belongs to the state before action t.
struct EpisodeRecord {
  std::vector<std::array<double, kObsDim>> obs;
  std::vector<Action> actions;
  std::vector<double> rewards;
  std::vector<uint8_t> dones;
  std::vector<std::vector<double>> states;
  int width = 0, height = 0;
  std::vector<uint8_t> images;  // T x height x width x 3 (empty without renderer)
};

EpisodeResult run_episode(Env& env, Policy& policy, const EpisodeOptions& options,
                          EpisodeRecord* record = nullptr);

// Re-simulates a recorded episode: sets states[0], applies the actions and compares every
// following state and observation with the recorded ones.
struct ReplayReport {
  int steps = 0;
  bool bitwise_equal = true;
  double max_state_error = 0;  // max |recorded - replayed| over all states
  int first_mismatch_step = -1;
  bool success = false;  // success predicate met during the replay
};
ReplayReport replay_episode(Env& env, const std::vector<std::vector<double>>& states,
                            const std::vector<Action>& actions);

}  // namespace fdp::sim
