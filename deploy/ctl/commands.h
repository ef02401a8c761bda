#pragma once
// fdp_ctl's commands other than eval, each on a GraphMonitor (one DDS participant):
//   status                 live components (index, state, host, pid, architecture, parameter
//                          version, frozen, reply-time percentiles from the router), routers
//                          (requests, batch sizes, degraded / failed counts, latency), workers;
//   freeze / unfreeze I    a ControlCommand, confirmed by component I's announcement;
//   remove-component I     asks the actor of I to drain and exit, confirmed by its announcement
//                          going away;
//   add-component          starts an actor here (detached, logging to a file) and waits until it
//                          serves, or prints the command line for another host.
// Each returns the process exit code (0 on success) and prints what happened.
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "common/json.h"
#include "deploy/ctl/graph_monitor.h"

namespace fdp::ctl {

// What `status` shows, listened for `listen`: {"schema": "fdp.status", "domain", "topic_prefix",
// "partition", "listened_ms", "live_components", "components": [{"index", "state", "actor",
// "host", "pid", "architecture", "parameter_version", "frozen", "reply_p50_us",
// "reply_p90_us"}], "routers" / "actors" / "workers": [{"id", "statistics": {name: value}}]}.
json::Json status_snapshot(GraphMonitor& monitor, std::chrono::milliseconds listen);
// The snapshot as the status table; an empty one says which domain and prefix were searched.
void print_status(const json::Json& status, std::FILE* out);

int set_frozen(GraphMonitor& monitor, int64_t component, bool frozen,
               std::chrono::milliseconds timeout);

int remove_component(GraphMonitor& monitor, int64_t component, std::chrono::milliseconds timeout);

struct AddComponent {
  std::string checkpoint;
  int64_t component = 0;
  bool await_parameters = false;  // a new component the learner will stream (new-component)
  int64_t source = 0;
  std::string host;                    // empty or this host: start it here; else print the command
  std::string actor_binary;            // empty: next to fdp_ctl in the build tree, else PATH
  std::string log_file;                // empty: fdp_actor_<component>.log in the working directory
  std::vector<std::string> transport;  // transport_args() of the graph
};
int add_component(GraphMonitor& monitor, const AddComponent& request,
                  std::chrono::milliseconds timeout);

}  // namespace fdp::ctl
