#pragma once
// The router's view of which components are being served: built from ComponentAnnouncements
// (keyed by component index, transient-local) and from writer liveliness, so a killed actor
// drops out about one liveliness lease after its death and a restarted or newly added actor is
// used from the next request. Thread-safe: fed from middleware callbacks, read by the serving
// loop.
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/log_limit.h"
#include "transport/participant.h"

namespace fdp::router {

struct LiveComponent {
  int64_t index = 0;
  uint64_t parameter_version = 0;
  uint64_t architecture_hash = 0;
  bool frozen = false;
  std::string actor_id, host;
  uint32_t pid = 0;
};

class ComponentRegistry {
 public:
  // Components 0..architecture_hashes.size()-1 are the ones this router has weights for; an
  // announcement must carry the matching architecture hash to be used.
  explicit ComponentRegistry(std::vector<uint64_t> architecture_hashes);

  void on_announcement(const transport::ComponentAnnouncement& a,
                       const transport::SampleInfo& info);
  void on_liveliness(const transport::LivelinessEvent& e);

  // Serving, alive, known index, matching architecture; ascending index.
  std::vector<LiveComponent> live() const;
  // Newest announced parameter version of a component (0 when never announced).
  uint64_t announced_version(int64_t index) const;
  bool is_live(int64_t index) const;
  // An alive, serving announcement for `index`, whatever its index and architecture (a
  // component the router does not weigh yet: new-component adaptation).
  std::optional<LiveComponent> serving(int64_t index) const;
  // The router grew (streamed router with more outputs): components 0..hashes.size()-1.
  void set_architecture_hashes(std::vector<uint64_t> hashes);
  // Called (outside the lock) after any change, e.g. to wake a thread waiting on replies.
  void set_on_change(std::function<void()> f) { on_change_ = std::move(f); }
  int64_t size() const;
  // Announcements refused before they were kept: a component index at or above
  // transport::kMaxComponents, an actor id or host longer than transport::kMaxIdBytes.
  uint64_t refused() const;

 private:
  struct Entry {
    transport::ComponentAnnouncement announcement;
    uint64_t publication = 0;
    bool present = false;  // an alive instance (not disposed, has writers)
    bool alive = true;     // its writer's liveliness
  };
  bool usable(const Entry& e) const;
  bool warn_once(int64_t index, uint64_t hash);  // requires mutex_

  std::vector<uint64_t> hashes_;
  mutable std::mutex mutex_;
  std::map<int64_t, Entry> entries_;
  std::set<std::pair<int64_t, uint64_t>> warned_;  // (index, hash) already warned about
  uint64_t refused_ = 0;
  log::Limit refusal_log_;  // refused announcements: a peer can send them at will
  std::function<void()> on_change_;
};

}  // namespace fdp::router
