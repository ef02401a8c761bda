#include "router_service/component_registry.h"

#include "common/log.h"

namespace fdp::router {
namespace tp = fdp::transport;
namespace {
auto logger() { return log::get("router"); }
}  // namespace

ComponentRegistry::ComponentRegistry(std::vector<uint64_t> architecture_hashes)
    : hashes_(std::move(architecture_hashes)) {}

bool ComponentRegistry::usable(const Entry& e) const {
  const auto& a = e.announcement;
  return e.present && e.alive && a.state == tp::ComponentState::kServing &&
         a.component_index < hashes_.size() && a.architecture_hash == hashes_[a.component_index];
}

void ComponentRegistry::on_announcement(const tp::ComponentAnnouncement& a,
                                        const tp::SampleInfo& info) {
  const int64_t index = a.component_index;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto& e = entries_[index];
    const bool was = usable(e);
    if (info.instance_state != tp::InstanceState::kAlive || !info.valid_data) {
      e.present = false;
    } else {
      e.announcement = a;
      e.publication = info.publication;
      e.present = true;
      e.alive = true;
      if (index >= size()) {
        if (warned_.insert({index, a.architecture_hash}).second) {
          logger()->warn(
              "ignoring {}: it serves component {}, but this router has weights for {} "
              "components (0..{})",
              a.actor_id, index, size(), size() - 1);
        }
      } else if (a.architecture_hash != hashes_[index]) {
        if (warned_.insert({index, a.architecture_hash}).second) {
          logger()->warn(
              "ignoring {}: component {} has architecture hash {:016x}, the router's checkpoint "
              "{:016x}",
              a.actor_id, index, a.architecture_hash, hashes_[index]);
        }
      }
    }
    const bool now = usable(e);
    if (was != now) {
      logger()->info("component {} {} ({}, version {})", index, now ? "live" : "gone",
                     e.announcement.actor_id, e.announcement.parameter_version);
    }
  }
  if (on_change_) on_change_();
}

void ComponentRegistry::on_liveliness(const tp::LivelinessEvent& ev) {
  if (ev.alive_count_change == 0 && ev.not_alive_count_change == 0) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& [index, e] : entries_) {
      if (e.publication != ev.publication) continue;
      const bool alive = ev.alive_count_change > 0;
      if (e.alive != alive) {
        e.alive = alive;
        logger()->info("component {} ({}) liveliness {}", index, e.announcement.actor_id,
                       alive ? "regained" : "lost");
      }
    }
  }
  if (on_change_) on_change_();
}

std::vector<LiveComponent> ComponentRegistry::live() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<LiveComponent> out;
  for (const auto& [index, e] : entries_) {
    if (!usable(e)) continue;
    const auto& a = e.announcement;
    out.push_back({index, a.parameter_version, a.frozen, a.actor_id, a.host, a.pid});
  }
  return out;
}

uint64_t ComponentRegistry::announced_version(int64_t index) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = entries_.find(index);
  return it == entries_.end() ? 0 : it->second.announcement.parameter_version;
}

bool ComponentRegistry::is_live(int64_t index) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = entries_.find(index);
  return it != entries_.end() && usable(it->second);
}

}  // namespace fdp::router
