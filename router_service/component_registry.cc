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
  if (auto why = tp::announcement_problem(a, info.valid_data); !why.empty()) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++refused_;
    }
    if (auto n = refusal_log_.admit())
      logger()->warn("announcement refused: {}{}", why, log::left_out(*n));
    return;
  }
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
      const auto k = static_cast<int64_t>(hashes_.size());
      if (index >= k) {
        if (warn_once(index, a.architecture_hash)) {
          logger()->info(
              "{} serves component {}; this router weighs {} components (0..{}) and uses it once "
              "a streamed router with {} outputs arrives",
              a.actor_id, index, k, k - 1, index + 1);
        }
      } else if (a.architecture_hash != hashes_[index]) {
        if (warn_once(index, a.architecture_hash)) {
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

bool ComponentRegistry::warn_once(int64_t index, uint64_t hash) {
  // The set is bounded too: past kMaxPeers pairs, nothing more is warned about.
  return warned_.size() < tp::kMaxPeers && warned_.insert({index, hash}).second;
}

uint64_t ComponentRegistry::refused() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return refused_;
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
    out.push_back(
        {index, a.parameter_version, a.architecture_hash, a.frozen, a.actor_id, a.host, a.pid});
  }
  return out;
}

std::optional<LiveComponent> ComponentRegistry::serving(int64_t index) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = entries_.find(index);
  if (it == entries_.end()) return std::nullopt;
  const auto& e = it->second;
  const auto& a = e.announcement;
  if (!e.present || !e.alive || a.state != tp::ComponentState::kServing) return std::nullopt;
  return LiveComponent{
      index, a.parameter_version, a.architecture_hash, a.frozen, a.actor_id, a.host, a.pid};
}

void ComponentRegistry::set_architecture_hashes(std::vector<uint64_t> hashes) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    hashes_ = std::move(hashes);
  }
  if (on_change_) on_change_();
}

int64_t ComponentRegistry::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int64_t>(hashes_.size());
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
