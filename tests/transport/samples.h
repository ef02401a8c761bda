#pragma once
// Fully populated messages (every field off its default) and field-by-field comparisons written
// out by hand, independently of transport/detail/fields.h.
#include <gtest/gtest.h>

#include "transport/messages.h"

namespace fdp::testing {
namespace tp = fdp::transport;

inline tp::ActionRequest make_action_request(size_t image_bytes = 6) {
  tp::ActionRequest m;
  m.client_id = "sim-worker-7";
  m.request_id = 0x1122334455667788ull;
  m.task_id = 42;
  m.observation = {0.5f, -1.25f, 3.0e-7f, 1e20f, -0.0f, 7.75f};
  m.observation_dims = {2, 3};
  m.image.resize(image_bytes);
  for (size_t i = 0; i < image_bytes; ++i) m.image[i] = static_cast<uint8_t>((i * 37 + 11) & 0xff);
  m.image_dims = {1, 1, static_cast<uint32_t>(image_bytes / 3), 3};
  m.seed = 0xdeadbeefcafef00dull;
  m.top_k = 2;
  m.deadline_us = 250000;
  m.sent_time_ns = -1234567890123ll;
  return m;
}
inline void expect_eq(const tp::ActionRequest& a, const tp::ActionRequest& b) {
  EXPECT_EQ(a.client_id, b.client_id);
  EXPECT_EQ(a.request_id, b.request_id);
  EXPECT_EQ(a.task_id, b.task_id);
  EXPECT_EQ(a.observation, b.observation);
  EXPECT_EQ(a.observation_dims, b.observation_dims);
  EXPECT_EQ(a.image, b.image);
  EXPECT_EQ(a.image_dims, b.image_dims);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.top_k, b.top_k);
  EXPECT_EQ(a.deadline_us, b.deadline_us);
  EXPECT_EQ(a.sent_time_ns, b.sent_time_ns);
}

inline tp::ActionReply make_action_reply() {
  tp::ActionReply m;
  m.client_id = "sim-worker-7";
  m.request_id = 99;
  m.actions = {0.1f, 0.2f, -0.3f, 0.4f, 0.5f, -0.6f, 0.7f, 0.8f};
  m.action_dims = {2, 4};
  m.execute_from = 1;
  m.execute_count = 3;
  m.weights = {0.25f, 0.5f, 0.125f, 0.125f};
  m.components_used = {0, 1, 3};
  m.parameter_versions = {7, 8, 0xffffffffffull};
  m.degraded = true;
  m.status = tp::Status::kDeadlineExceeded;
  m.error = "component 2 missed step 4 deadline";
  m.sent_time_ns = 555;
  return m;
}
inline void expect_eq(const tp::ActionReply& a, const tp::ActionReply& b) {
  EXPECT_EQ(a.client_id, b.client_id);
  EXPECT_EQ(a.request_id, b.request_id);
  EXPECT_EQ(a.actions, b.actions);
  EXPECT_EQ(a.action_dims, b.action_dims);
  EXPECT_EQ(a.execute_from, b.execute_from);
  EXPECT_EQ(a.execute_count, b.execute_count);
  EXPECT_EQ(a.weights, b.weights);
  EXPECT_EQ(a.components_used, b.components_used);
  EXPECT_EQ(a.parameter_versions, b.parameter_versions);
  EXPECT_EQ(a.degraded, b.degraded);
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.error, b.error);
  EXPECT_EQ(a.sent_time_ns, b.sent_time_ns);
}

inline tp::ScoreRequest make_score_request() {
  tp::ScoreRequest m;
  m.router_id = "router-a";
  m.request_id = 123456789;
  m.step_index = 3;
  m.timestep = 71;
  for (int i = 0; i < 2 * 16 * 4; ++i) m.noisy_actions.push_back(0.01f * i - 0.5f);
  m.action_dims = {2, 16, 4};
  m.conditioning = {1.f, 2.f, 3.f, 4.f, 5.f, 6.f};
  m.conditioning_dims = {2, 3};
  m.target_components = {0, 2, 3};
  m.deadline_ns = 1765000000123456789ull;
  return m;
}
inline void expect_eq(const tp::ScoreRequest& a, const tp::ScoreRequest& b) {
  EXPECT_EQ(a.router_id, b.router_id);
  EXPECT_EQ(a.request_id, b.request_id);
  EXPECT_EQ(a.step_index, b.step_index);
  EXPECT_EQ(a.timestep, b.timestep);
  EXPECT_EQ(a.noisy_actions, b.noisy_actions);
  EXPECT_EQ(a.action_dims, b.action_dims);
  EXPECT_EQ(a.conditioning, b.conditioning);
  EXPECT_EQ(a.conditioning_dims, b.conditioning_dims);
  EXPECT_EQ(a.target_components, b.target_components);
  EXPECT_EQ(a.deadline_ns, b.deadline_ns);
}

inline tp::ScoreReply make_score_reply() {
  tp::ScoreReply m;
  m.router_id = "router-a";
  m.request_id = 123456789;
  m.step_index = 3;
  m.component_index = 2;
  m.parameter_version = 17;
  m.eps = {-1.f, 0.f, 1.f, 2.5f};
  m.eps_dims = {1, 2, 2};
  m.status = tp::Status::kBadRequest;
  m.error = "noisy_actions has 63 floats, expected 64";
  m.compute_us = 812;
  return m;
}
inline void expect_eq(const tp::ScoreReply& a, const tp::ScoreReply& b) {
  EXPECT_EQ(a.router_id, b.router_id);
  EXPECT_EQ(a.request_id, b.request_id);
  EXPECT_EQ(a.step_index, b.step_index);
  EXPECT_EQ(a.component_index, b.component_index);
  EXPECT_EQ(a.parameter_version, b.parameter_version);
  EXPECT_EQ(a.eps, b.eps);
  EXPECT_EQ(a.eps_dims, b.eps_dims);
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.error, b.error);
  EXPECT_EQ(a.compute_us, b.compute_us);
}

inline tp::ComponentAnnouncement make_announcement() {
  tp::ComponentAnnouncement m;
  m.component_index = 5;
  m.architecture_hash = 0x0123456789abcdefull;
  m.parameter_version = 31;
  m.frozen = true;
  m.host = "host-b";
  m.pid = 4242;
  m.state = tp::ComponentState::kDraining;
  m.actor_id = "actor-5";
  return m;
}
inline void expect_eq(const tp::ComponentAnnouncement& a, const tp::ComponentAnnouncement& b) {
  EXPECT_EQ(a.component_index, b.component_index);
  EXPECT_EQ(a.architecture_hash, b.architecture_hash);
  EXPECT_EQ(a.parameter_version, b.parameter_version);
  EXPECT_EQ(a.frozen, b.frozen);
  EXPECT_EQ(a.host, b.host);
  EXPECT_EQ(a.pid, b.pid);
  EXPECT_EQ(a.state, b.state);
  EXPECT_EQ(a.actor_id, b.actor_id);
}

inline tp::ControlCommand make_control() {
  tp::ControlCommand m;
  m.command_id = 77;
  m.sender_id = "fdp_ctl";
  m.target_id = "actor-2";
  m.command = tp::Command::kFreeze;
  m.component_index = 2;
  m.argument = "--because test";
  return m;
}
inline void expect_eq(const tp::ControlCommand& a, const tp::ControlCommand& b) {
  EXPECT_EQ(a.command_id, b.command_id);
  EXPECT_EQ(a.sender_id, b.sender_id);
  EXPECT_EQ(a.target_id, b.target_id);
  EXPECT_EQ(a.command, b.command);
  EXPECT_EQ(a.component_index, b.component_index);
  EXPECT_EQ(a.argument, b.argument);
}

inline tp::EpisodeResult make_episode() {
  tp::EpisodeResult m;
  m.worker_id = "sim-3";
  m.episode_index = 1001;
  m.task_id = 4;
  m.task_name = "drawer-open";
  m.seed = 8;
  m.success = true;
  m.steps = 187;
  m.total_reward = 12.5f;
  m.duration_s = 3.25f;
  m.policy = "router";
  m.eval_id = "eval-h-7";
  m.attempt = 1;
  m.error = "";
  m.video = {0, 0, 0, 0x18, 'f', 't', 'y', 'p', 0xff};
  return m;
}
inline tp::EpisodeRequest make_episode_request() {
  tp::EpisodeRequest m;
  m.eval_id = "eval-h-7";
  m.worker_id = "sim-host-42";
  m.episode_index = 17;
  m.attempt = 2;
  m.task_name = "door-open";
  m.seed = 1234567890123ull;
  m.top_k = 2;
  m.video_width = 320;
  m.video_height = 240;
  return m;
}
inline void expect_eq(const tp::EpisodeRequest& a, const tp::EpisodeRequest& b) {
  EXPECT_EQ(a.eval_id, b.eval_id);
  EXPECT_EQ(a.worker_id, b.worker_id);
  EXPECT_EQ(a.episode_index, b.episode_index);
  EXPECT_EQ(a.attempt, b.attempt);
  EXPECT_EQ(a.task_name, b.task_name);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.top_k, b.top_k);
  EXPECT_EQ(a.video_width, b.video_width);
  EXPECT_EQ(a.video_height, b.video_height);
}
inline void expect_eq(const tp::EpisodeResult& a, const tp::EpisodeResult& b) {
  EXPECT_EQ(a.worker_id, b.worker_id);
  EXPECT_EQ(a.episode_index, b.episode_index);
  EXPECT_EQ(a.task_id, b.task_id);
  EXPECT_EQ(a.task_name, b.task_name);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.success, b.success);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.total_reward, b.total_reward);
  EXPECT_EQ(a.duration_s, b.duration_s);
  EXPECT_EQ(a.policy, b.policy);
  EXPECT_EQ(a.eval_id, b.eval_id);
  EXPECT_EQ(a.attempt, b.attempt);
  EXPECT_EQ(a.error, b.error);
  EXPECT_EQ(a.video, b.video);
}

inline tp::Statistics make_statistics() {
  tp::Statistics m;
  m.source_id = "router-a";
  m.time_ns = 1700000000123456789ll;
  m.names = {"latency_p50_us", "latency_p90_us", "", "drops"};
  m.values = {812.5, 1200.25, -0.0, 3};
  return m;
}
inline void expect_eq(const tp::Statistics& a, const tp::Statistics& b) {
  EXPECT_EQ(a.source_id, b.source_id);
  EXPECT_EQ(a.time_ns, b.time_ns);
  EXPECT_EQ(a.names, b.names);
  EXPECT_EQ(a.values, b.values);
}

inline tp::ParameterChunk make_chunk() {
  tp::ParameterChunk m;
  m.module_name = "component.1";
  m.component_index = 1;
  m.version = 12;
  m.chunk_index = 2;
  m.chunk_count = 5;
  m.total_bytes = 5 * 1000;
  for (int i = 0; i < 1000; ++i) m.data.push_back(static_cast<uint8_t>(255 - i % 256));
  m.hash = "9f86d081884c7d659a2feaa0c55ad015";
  for (int k = 0; k < 64; ++k) m.signature.push_back(static_cast<uint8_t>(255 - k));
  return m;
}
inline void expect_eq(const tp::ParameterChunk& a, const tp::ParameterChunk& b) {
  EXPECT_EQ(a.module_name, b.module_name);
  EXPECT_EQ(a.component_index, b.component_index);
  EXPECT_EQ(a.version, b.version);
  EXPECT_EQ(a.chunk_index, b.chunk_index);
  EXPECT_EQ(a.chunk_count, b.chunk_count);
  EXPECT_EQ(a.total_bytes, b.total_bytes);
  EXPECT_EQ(a.data, b.data);
  EXPECT_EQ(a.hash, b.hash);
  EXPECT_EQ(a.signature, b.signature);
}

}  // namespace fdp::testing
