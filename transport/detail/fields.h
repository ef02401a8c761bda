#pragma once
// Field lists of every message, in idl/fdp.idl order, for the backends' conversions between the
// plain structs and the generated vendor types (field names are identical on all three).
// The round-trip tests in tests/transport check every field by hand, so a field missing here
// fails them.
// clang-format off

#define FDP_FIELDS_ActionRequest(F) \
  F(client_id) \
  F(request_id) \
  F(task_id) \
  F(observation) \
  F(observation_dims) \
  F(image) \
  F(image_dims) \
  F(seed) \
  F(top_k) \
  F(deadline_us) \
  F(sent_time_ns)

#define FDP_FIELDS_ActionReply(F) \
  F(client_id) \
  F(request_id) \
  F(actions) \
  F(action_dims) \
  F(execute_from) \
  F(execute_count) \
  F(weights) \
  F(components_used) \
  F(parameter_versions) \
  F(degraded) \
  F(status) \
  F(error) \
  F(sent_time_ns)

#define FDP_FIELDS_ScoreRequest(F) \
  F(router_id) \
  F(request_id) \
  F(step_index) \
  F(timestep) \
  F(noisy_actions) \
  F(action_dims) \
  F(conditioning) \
  F(conditioning_dims) \
  F(target_components) \
  F(deadline_ns) \
  F(timesteps)

#define FDP_FIELDS_ScoreReply(F) \
  F(router_id) \
  F(request_id) \
  F(step_index) \
  F(component_index) \
  F(parameter_version) \
  F(eps) \
  F(eps_dims) \
  F(status) \
  F(error) \
  F(compute_us)

#define FDP_FIELDS_ComponentAnnouncement(F) \
  F(component_index) \
  F(architecture_hash) \
  F(parameter_version) \
  F(frozen) \
  F(host) \
  F(pid) \
  F(state) \
  F(actor_id)

#define FDP_FIELDS_ControlCommand(F) \
  F(command_id) \
  F(sender_id) \
  F(target_id) \
  F(command) \
  F(component_index) \
  F(argument)

#define FDP_FIELDS_EpisodeRequest(F) \
  F(eval_id) \
  F(worker_id) \
  F(episode_index) \
  F(attempt) \
  F(task_name) \
  F(seed) \
  F(top_k) \
  F(video_width) \
  F(video_height)

#define FDP_FIELDS_EpisodeResult(F) \
  F(worker_id) \
  F(episode_index) \
  F(task_id) \
  F(task_name) \
  F(seed) \
  F(success) \
  F(steps) \
  F(total_reward) \
  F(duration_s) \
  F(policy) \
  F(eval_id) \
  F(attempt) \
  F(error) \
  F(video)

#define FDP_FIELDS_Statistics(F) \
  F(source_id) \
  F(time_ns) \
  F(names) \
  F(values)

#define FDP_FIELDS_ParameterChunk(F) \
  F(module_name) \
  F(component_index) \
  F(version) \
  F(chunk_index) \
  F(chunk_count) \
  F(total_bytes) \
  F(data) \
  F(hash)                              \
  F(signature)

// Applies M(Name) to every message type.
#define FDP_FOR_EACH_MESSAGE(M) \
  M(ActionRequest) M(ActionReply) M(ScoreRequest) M(ScoreReply) M(ComponentAnnouncement) \
  M(ControlCommand) M(EpisodeRequest) M(EpisodeResult) M(Statistics) M(ParameterChunk)
// clang-format on
