#pragma once
// A graph file (proto/fdp/graph.proto, protobuf text format) parsed, checked and expanded: the
// immutable description of a graph of processes. Every process is expanded into its instances
// with parameters and ${index} substituted; only the executable's location is left to
// binaries.h. The mutable state of running processes lives in supervisor.h.
//
//   auto graph = fdp::launch::GraphFile::load("deploy/graphs/one_host.pbtxt", {{"K", "4"}});
//   for (const auto& p : graph.processes()) ...
//
// Errors: fdp::InputError "FILE:LINE: process NAME: ... 'VALUE' ..." for anything unusable.
#include <chrono>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace fdp::launch {

enum class Role { kActor, kRouter, kSim, kLearner, kOther };
const char* to_string(Role role);  // "actor", "router", ...

enum class RestartPolicy { kNever, kOnFailure, kAlways };
const char* to_string(RestartPolicy policy);  // "never", "on-failure", "always"

struct Restart {
  RestartPolicy policy = RestartPolicy::kNever;
  std::chrono::milliseconds initial_backoff{1000};
  std::chrono::milliseconds max_backoff{30000};
  double multiplier = 2;
  std::chrono::milliseconds reset_after{60000};
  std::optional<int> max_restarts;  // nullopt: unlimited

  // Back-off before the n-th consecutive restart (n >= 1): initial * multiplier^(n-1), capped.
  std::chrono::milliseconds backoff(int n) const;
};

// Where an instance talks over DDS, with the launcher's defaults filled in (vendor: FDP_DDS,
// else fastdds; domain: FDP_DDS_DOMAIN, else 0).
struct DdsPlace {
  std::string vendor;  // "fastdds" | "cyclonedds"
  int domain = 0;
  std::string topic_prefix;
  std::string partition;
  std::string profile;  // empty: the child's default (loopback)
  std::vector<std::string> interfaces;
  std::vector<std::string> peers;
  std::string secure;  // DDS-Security folder; empty: plain DDS

  // --dds V --domain D [--topic-prefix P] [--partition ..] [--dds-profile ..] [--dds-interface
  // ..]... [--dds-peer ..]... [--secure DIR] (transport/cli.h).
  std::vector<std::string> flags() const;
  bool operator<(const DdsPlace& o) const;  // to share one participant per place
};

struct Gate {
  std::vector<std::string> ready;   // process names
  std::vector<std::string> exited;  // process names
  int live_components = 0;          // 0: no DDS condition
  std::string router_source = "router";
  std::chrono::milliseconds timeout{0};  // 0: forever

  bool empty() const { return ready.empty() && exited.empty() && live_components == 0; }
};

struct Instance {
  std::string name;  // the process name
  int index = 0;
  std::string label;              // "name.index"
  std::string binary;             // as written (substituted) or the role's binary name
  std::vector<std::string> args;  // substituted, DDS flags appended when the process wants them
  std::string host;               // empty: whichever host runs the launcher
  DdsPlace dds;
  std::vector<std::pair<std::string, std::string>> env;  // the graph's, then the process's
};

// Instances one process block may expand into (count, or its count_param's value).
inline constexpr int kMaxInstances = 1024;

struct ProcessSpec {
  std::string name;
  Role role = Role::kOther;
  int count = 1;
  Restart restart;
  Gate gate;
  bool dds_flags = true;
  int line = 0;  // of the process block in the graph file
  std::vector<Instance> instances;
};

using Overrides = std::map<std::string, std::string>;

class GraphFile {
 public:
  // Reads, parses and checks a graph file; `overrides` are the --set values.
  static GraphFile load(const std::string& path, const Overrides& overrides = {});
  // The same from text; `origin` names it in errors (a path).
  static GraphFile parse(const std::string& text, const std::string& origin,
                         const Overrides& overrides = {});

  const std::string& origin() const { return origin_; }
  const std::string& name() const { return name_; }
  // Every parameter with its value (default or --set).
  const std::map<std::string, std::string>& parameters() const { return parameters_; }
  const std::vector<ProcessSpec>& processes() const { return processes_; }
  const ProcessSpec* find(const std::string& name) const;
  const std::string& exit_with() const { return exit_with_; }

  // Whether `instance` runs on `host` (an instance without a host runs on every launcher's).
  static bool runs_on(const Instance& instance, const std::string& host);
  // Checks what depends on the launcher's host: a `ready`/`exited` gate can only be watched on
  // the host that runs both processes. Throws fdp::InputError naming both hosts.
  void check_for_host(const std::string& host) const;

 private:
  std::string origin_;
  std::string name_;
  std::map<std::string, std::string> parameters_;
  std::vector<ProcessSpec> processes_;
  std::string exit_with_;
  int exit_with_line_ = 0;
};

// "name=value" (a --set argument) split at the first '='; throws fdp::InputError otherwise.
std::pair<std::string, std::string> parse_assignment(const std::string& text);

}  // namespace fdp::launch
