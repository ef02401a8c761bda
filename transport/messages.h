#pragma once
// The fdp messages as plain C++ structs: what application code reads and writes, whatever the
// DDS vendor. One struct per type in idl/fdp.idl (same fields, same order); the backends convert
// to and from the generated vendor types inside transport/. Shapes ("*_dims") are row-major;
// an empty shape means the tensor is absent.
#include <cstdint>
#include <string>
#include <vector>

namespace fdp::transport {

// Status of a reply (ActionReply::status, ScoreReply::status). Carried as int32 on the wire.
enum class Status : int32_t {
  kOk = 0,
  kBadRequest = 1,        // malformed request: wrong length, unknown step, bad dims
  kUnknownComponent = 2,  // a target component this process does not serve
  kUnavailable = 3,       // no live component / not ready
  kDeadlineExceeded = 4,
  kInternal = 5,
};

// Life cycle of an actor (ComponentAnnouncement::state).
enum class ComponentState : int32_t {
  kStarting = 0,
  kServing = 1,
  kDraining = 2,
  kStopped = 3,
};

// ControlCommand::command.
enum class Command : int32_t {
  kStatus = 0,  // publish statistics / announcement now
  kFreeze = 1,  // stop accepting parameter updates for component_index
  kUnfreeze = 2,
  kShutdown = 3,  // drain and exit
  kReload = 4,    // reload parameters (argument: checkpoint path)
  kCustom = 100,  // argument carries the meaning (tests, tools)
};

struct ActionRequest {
  std::string client_id;
  uint64_t request_id = 0;
  uint32_t task_id = 0;
  std::vector<float> observation;
  std::vector<uint32_t> observation_dims;
  std::vector<uint8_t> image;
  std::vector<uint32_t> image_dims;
  uint64_t seed = 0;
  uint32_t top_k = 0;
  uint32_t deadline_us = 0;
  int64_t sent_time_ns = 0;
};

struct ActionReply {
  std::string client_id;
  uint64_t request_id = 0;
  std::vector<float> actions;
  std::vector<uint32_t> action_dims;  // [horizon, action_dim] (or [batch, horizon, action_dim])
  uint32_t execute_from = 0;          // rows [from, from + count) of the chunk are executed
  uint32_t execute_count = 0;
  std::vector<float> weights;
  std::vector<uint32_t> components_used;
  std::vector<uint64_t> parameter_versions;
  bool degraded = false;
  Status status = Status::kOk;
  std::string error;
  int64_t sent_time_ns = 0;
};

struct ScoreRequest {
  std::string router_id;
  uint64_t request_id = 0;
  uint32_t step_index = 0;
  uint32_t timestep = 0;
  std::vector<float> noisy_actions;
  std::vector<uint32_t> action_dims;
  std::vector<float> conditioning;
  std::vector<uint32_t> conditioning_dims;
  std::vector<uint32_t> target_components;
  // When the router stops waiting for this step (system clock, ns since the epoch; 0: no
  // deadline). An actor that receives it later skips the work.
  uint64_t deadline_ns = 0;
  // The timestep of each batch row, when the rows are at different steps (a router admits new
  // requests into the batch in flight at every step); empty: `timestep` for every row.
  std::vector<uint32_t> timesteps;
};

// A ScoreRequest without data is a readiness ping: the router sends it to an actor it has just
// discovered until the actor answers (status ok, no eps), which proves both directions of the
// request/reply path matched. Its request_id is kPingRequestId, never a batch id.
constexpr uint64_t kPingRequestId = 0;
inline bool is_readiness_ping(const ScoreRequest& r) {
  return r.noisy_actions.empty() && r.action_dims.empty() && r.conditioning.empty() &&
         r.conditioning_dims.empty();
}

struct ScoreReply {
  std::string router_id;
  uint64_t request_id = 0;
  uint32_t step_index = 0;
  uint32_t component_index = 0;
  uint64_t parameter_version = 0;
  std::vector<float> eps;
  std::vector<uint32_t> eps_dims;
  Status status = Status::kOk;
  std::string error;
  uint32_t compute_us = 0;
};

// Keyed by component_index.
struct ComponentAnnouncement {
  uint32_t component_index = 0;
  uint64_t architecture_hash = 0;
  uint64_t parameter_version = 0;
  bool frozen = false;
  std::string host;
  uint32_t pid = 0;
  ComponentState state = ComponentState::kStarting;
  std::string actor_id;
};

struct ControlCommand {
  uint64_t command_id = 0;
  std::string sender_id;
  std::string target_id;
  Command command = Command::kStatus;
  int32_t component_index = -1;
  std::string argument;
};

struct EpisodeRequest {
  std::string eval_id;
  std::string worker_id;
  uint64_t episode_index = 0;
  uint32_t attempt = 0;
  std::string task_name;
  uint64_t seed = 0;
  uint32_t top_k = 0;
  uint32_t video_width = 0;  // > 0: film the episode and send the mp4 back (EpisodeResult::video)
  uint32_t video_height = 0;
};

struct EpisodeResult {
  std::string worker_id;
  uint64_t episode_index = 0;
  uint32_t task_id = 0;
  std::string task_name;
  uint64_t seed = 0;
  bool success = false;
  uint32_t steps = 0;  // to the first success, else the episode's length
  float total_reward = 0;
  float duration_s = 0;
  std::string policy;
  std::string eval_id;
  uint32_t attempt = 0;
  std::string error;
  std::vector<uint8_t> video;  // mp4, when the request asked for one
};

// Bounds of an episode film on the wire: a worker sends nothing larger, a coordinator refuses
// anything larger (a 320x240 film of a 150-step episode is about 0.3 MB).
inline constexpr size_t kMaxEpisodeVideoBytes = size_t(32) << 20;
inline constexpr uint32_t kMaxEpisodeVideoSide = 1920;
inline bool film_size_ok(uint32_t width, uint32_t height) {
  return width > 0 && height > 0 && width <= kMaxEpisodeVideoSide && height <= kMaxEpisodeVideoSide;
}

// What a receiver keeps of what peers say about themselves. DDS hands over strings and
// sequences of any length, and a peer may invent a new id, component index or source for every
// sample; so ids are refused above kMaxIdBytes before they are kept, queued or written to a
// report, and per-peer state is kept for at most kMaxPeers peers and kMaxComponents component
// indices (also the DDS readers' instance limit, TopicQos::max_instances in transport/qos.h).
inline constexpr size_t kMaxIdBytes = 256;        // ids, hosts, module, task and statistic names
inline constexpr size_t kMaxPeers = 1024;         // routers, sources, workers per receiver
inline constexpr uint32_t kMaxComponents = 1024;  // component indices [0, kMaxComponents)
inline constexpr size_t kMaxErrorBytes = 4096;    // a peer's error text, as kept in a report
// Empty when `value` is short enough to be an id, else why not, naming `field`.
inline std::string id_problem(const char* field, const std::string& value) {
  if (value.size() <= kMaxIdBytes) return {};
  return std::string(field) + " has " + std::to_string(value.size()) + " bytes, at most " +
         std::to_string(kMaxIdBytes);
}
// Empty when an announcement is within bounds (index below kMaxComponents; with data, actor id
// and host within kMaxIdBytes; a disposal carries the key alone), else why not.
inline std::string announcement_problem(const ComponentAnnouncement& a, bool has_data) {
  if (a.component_index >= kMaxComponents) {
    return "component index " + std::to_string(a.component_index) + " (at most " +
           std::to_string(kMaxComponents - 1) + ")";
  }
  if (!has_data) return {};
  if (auto why = id_problem("actor_id", a.actor_id); !why.empty()) return why;
  return id_problem("host", a.host);
}
// A peer's error text cut to kMaxErrorBytes (marked when cut).
inline std::string bounded_error(const std::string& error) {
  if (error.size() <= kMaxErrorBytes) return error;
  return error.substr(0, kMaxErrorBytes) + "... (" + std::to_string(error.size()) + " bytes)";
}

struct Statistics {
  std::string source_id;
  int64_t time_ns = 0;
  std::vector<std::string> names;
  std::vector<double> values;
};

// At most this many values per Statistics sample (the router publishes about 40).
inline constexpr size_t kMaxStatisticsValues = 256;
// Empty when a Statistics sample is within bounds (source id and names no longer than
// kMaxIdBytes, names and values aligned, at most kMaxStatisticsValues), else why not.
inline std::string statistics_problem(const Statistics& s) {
  if (auto why = id_problem("source_id", s.source_id); !why.empty()) return why;
  if (s.names.size() != s.values.size() || s.names.size() > kMaxStatisticsValues) {
    return std::to_string(s.names.size()) + " names and " + std::to_string(s.values.size()) +
           " values (aligned, at most " + std::to_string(kMaxStatisticsValues) + ")";
  }
  for (const auto& n : s.names) {
    if (auto why = id_problem("a statistic's name", n); !why.empty()) return why;
  }
  return {};
}

struct ParameterChunk {
  std::string module_name;
  int32_t component_index = -1;
  uint64_t version = 0;
  uint32_t chunk_index = 0;
  uint32_t chunk_count = 0;
  uint64_t total_bytes = 0;
  std::vector<uint8_t> data;
  std::string hash;
  std::vector<uint8_t> signature;  // the learner's, the same in every chunk; empty: unsigned
};

}  // namespace fdp::transport
