#pragma once
// Uniform instance life cycle for keyed topics, on top of either vendor. Measured here: when a
// writer goes away (process killed, or exited cleanly) Fast DDS 2.9 readers never report its
// instances NOT_ALIVE_NO_WRITERS, and Cyclone readers do so only for some writers. The tracker
// remembers which writers (publication ids) keep each instance alive and, when a reader learns
// that a writer was lost (liveliness lost, or unmatched), yields a NO_WRITERS sample for every
// instance left without writers. Vendor-generated state changes for an instance already
// reported not alive are suppressed, so each alive -> not-alive transition is reported once.
#include <map>
#include <mutex>
#include <set>
#include <vector>

#include "transport/detail/endpoint.h"
#include "transport/messages.h"

namespace fdp::transport::detail {

template <typename Plain>
struct InstanceKey;  // specialised for keyed messages
template <>
struct InstanceKey<ComponentAnnouncement> {
  static uint64_t get(const ComponentAnnouncement& a) { return a.component_index; }
  static ComponentAnnouncement make(uint64_t key) {
    ComponentAnnouncement a;
    a.component_index = static_cast<uint32_t>(key);
    return a;
  }
};

template <typename Plain>
class InstanceTracker {
 public:
  // Updates the state with a vendor sample; false: suppress it (an instance already not alive).
  bool on_sample(const Plain& p, const SampleInfo& info) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto& inst = instances_[InstanceKey<Plain>::get(p)];
    if (info.instance_state == InstanceState::kAlive) {
      if (info.valid_data) inst.writers.insert(info.publication);
      inst.alive = true;
      return true;
    }
    inst.writers.erase(info.publication);
    if (!inst.alive) return false;
    inst.alive = false;
    return true;
  }

  // Writer `publication` was lost: NO_WRITERS samples for the instances it leaves orphaned.
  std::vector<std::pair<Plain, SampleInfo>> on_writer_lost(uint64_t publication) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<std::pair<Plain, SampleInfo>> out;
    for (auto& [key, inst] : instances_) {
      if (!inst.writers.erase(publication) || !inst.writers.empty() || !inst.alive) continue;
      inst.alive = false;
      SampleInfo info;
      info.valid_data = false;
      info.instance_state = InstanceState::kNoWriters;
      info.publication = publication;
      out.emplace_back(InstanceKey<Plain>::make(key), info);
    }
    return out;
  }

 private:
  struct Instance {
    std::set<uint64_t> writers;
    bool alive = false;
  };
  std::mutex mutex_;
  std::map<uint64_t, Instance> instances_;
};

}  // namespace fdp::transport::detail
