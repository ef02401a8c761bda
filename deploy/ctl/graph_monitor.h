#pragma once
// What a running graph says about itself, heard on one DDS participant: component
// announcements (transient-local, so a late listener hears every live actor), writer liveliness,
// and the Statistics every process publishes periodically (router, actors, simulation workers).
// Thread-safe; fed by middleware callbacks.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "transport/cli.h"
#include "transport/participant.h"

namespace fdp::ctl {

struct ComponentView {
  transport::ComponentAnnouncement announcement;
  bool present = false;  // alive instance (not disposed)
  bool alive = true;     // writer liveliness
};

struct StatsView {
  std::map<std::string, double> values;
  std::chrono::steady_clock::time_point heard;
  double value(const std::string& name, double otherwise = -1) const {
    auto it = values.find(name);
    return it == values.end() ? otherwise : it->second;
  }
};

class GraphMonitor {
 public:
  explicit GraphMonitor(std::shared_ptr<transport::Participant> participant);

  // Announced components, by index (present ones and those that went away while listening).
  std::map<int64_t, ComponentView> components() const;
  std::optional<ComponentView> component(int64_t index) const;
  // Latest statistics of each source whose id starts with `prefix` ("router", "actor", "sim").
  std::map<std::string, StatsView> statistics(const std::string& prefix) const;
  // Asks every process to announce itself and publish its statistics now (kStatus).
  void request_status();
  // Sends a command; returns its id.
  uint64_t send(transport::Command command, int32_t component_index,
                const std::string& target_id = "");
  // Waits until `pred()` holds (checked on every change and every 50 ms).
  bool wait_until(const std::function<bool()>& pred, std::chrono::milliseconds timeout);
  transport::Participant& participant() { return *participant_; }
  const std::string& id() const { return id_; }

 private:
  std::string id_;
  std::shared_ptr<transport::Participant> participant_;
  transport::Writer<transport::ControlCommand> control_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::map<int64_t, ComponentView> components_;
  std::map<uint64_t, int64_t> publications_;  // announcement writer -> component index
  std::map<std::string, StatsView> stats_;
  uint64_t next_command_ = 1;
  transport::Reader<transport::ComponentAnnouncement> announcements_;
  transport::Reader<transport::Statistics> statistics_;
};

// The flags that put a child process on the same DDS graph as `flags` describe.
std::vector<std::string> transport_args(const transport::TransportFlags& flags);

}  // namespace fdp::ctl
