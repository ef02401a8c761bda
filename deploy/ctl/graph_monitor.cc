#include "deploy/ctl/graph_monitor.h"

#include <condition_variable>

#include "common/bounded.h"
#include "common/process_info.h"
#include "transport/cli.h"

namespace fdp::ctl {
namespace tp = fdp::transport;

GraphMonitor::GraphMonitor(std::shared_ptr<tp::Participant> participant)
    : id_(process::make_id("ctl")), participant_(std::move(participant)) {
  control_ = participant_->create_writer<tp::ControlCommand>();
  tp::ReaderCallbacks<tp::ComponentAnnouncement> acb;
  acb.on_data = [this](const tp::ComponentAnnouncement& a, const tp::SampleInfo& info) {
    // What a peer announces is kept only within bounds (transport/messages.h).
    if (!tp::announcement_problem(a, info.valid_data).empty()) return;
    {
      std::lock_guard<std::mutex> lock(mu_);
      auto& c = components_[a.component_index];
      if (info.instance_state != tp::InstanceState::kAlive || !info.valid_data) {
        c.present = false;
      } else {
        c.announcement = a;
        c.present = true;
        c.alive = true;
        if (publications_.size() < tp::kMaxPeers || publications_.count(info.publication))
          publications_[info.publication] = a.component_index;
      }
    }
    cv_.notify_all();
  };
  acb.on_liveliness = [this](const tp::LivelinessEvent& e) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      auto it = publications_.find(e.publication);
      if (it != publications_.end() && (e.alive_count_change || e.not_alive_count_change))
        components_[it->second].alive = e.alive_count_change > 0;
    }
    cv_.notify_all();
  };
  announcements_ = participant_->create_reader<tp::ComponentAnnouncement>(acb);
  tp::ReaderCallbacks<tp::Statistics> scb;
  scb.on_data = [this](const tp::Statistics& s, const tp::SampleInfo& info) {
    if (!info.valid_data || !tp::statistics_problem(s).empty()) return;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (!stats_.count(s.source_id))
        bounded::make_room(stats_, tp::kMaxPeers, [](const StatsView& v) { return v.heard; });
      auto& v = stats_[s.source_id];
      v.values.clear();
      for (size_t i = 0; i < s.names.size(); ++i) v.values[s.names[i]] = s.values[i];
      v.heard = std::chrono::steady_clock::now();
    }
    cv_.notify_all();
  };
  statistics_ = participant_->create_reader<tp::Statistics>(scb);
}

std::map<int64_t, ComponentView> GraphMonitor::components() const {
  std::lock_guard<std::mutex> lock(mu_);
  return components_;
}

std::optional<ComponentView> GraphMonitor::component(int64_t index) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = components_.find(index);
  if (it == components_.end()) return std::nullopt;
  return it->second;
}

std::map<std::string, StatsView> GraphMonitor::statistics(const std::string& prefix) const {
  std::lock_guard<std::mutex> lock(mu_);
  std::map<std::string, StatsView> out;
  for (const auto& [id, v] : stats_) {
    if (id.rfind(prefix, 0) == 0) out[id] = v;
  }
  return out;
}

uint64_t GraphMonitor::send(tp::Command command, int32_t component_index,
                            const std::string& target_id) {
  // Volatile topic: a command sent before the processes' readers match would be lost.
  control_.wait_for_matched(1, std::chrono::seconds(3));
  tp::ControlCommand c;
  {
    std::lock_guard<std::mutex> lock(mu_);
    c.command_id = next_command_++;
  }
  c.sender_id = id_;
  c.target_id = target_id;
  c.command = command;
  c.component_index = component_index;
  control_.write(c);
  return c.command_id;
}

void GraphMonitor::request_status() { send(tp::Command::kStatus, -1); }

bool GraphMonitor::wait_until(const std::function<bool()>& pred,
                              std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() >= until) return false;
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, std::chrono::milliseconds(50));
  }
  return true;
}

std::vector<std::string> transport_args(const tp::TransportFlags& f) {
  std::vector<std::string> a = {"--dds", tp::to_string(f.vendor()), "--domain",
                                std::to_string(f.domain_id())};
  if (!f.topic_prefix.empty()) a.insert(a.end(), {"--topic-prefix", f.topic_prefix});
  if (!f.partition.empty()) a.insert(a.end(), {"--partition", f.partition});
  if (f.profile != "loopback") a.insert(a.end(), {"--dds-profile", f.profile});
  for (const auto& i : f.interfaces) a.insert(a.end(), {"--dds-interface", i});
  for (const auto& p : f.peers) a.insert(a.end(), {"--dds-peer", p});
  return a;
}

}  // namespace fdp::ctl
