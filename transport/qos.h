#pragma once
// QoS per topic kind. One table (qos_for) decides the QoS of every fdp topic so that writers and
// readers on either vendor always match; callers may start from it and adjust.
#include <chrono>
#include <string>

#include "transport/messages.h"

namespace fdp::transport {

enum class TopicKind {
  kRequest,       // ActionRequest, ScoreRequest: reliable, volatile, keep-last 64
  kReply,         // ActionReply, ScoreReply: reliable, volatile, keep-last 256
  kAnnouncement,  // ComponentAnnouncement: reliable, transient-local, keep-last 1 per instance
  kControl,       // ControlCommand: reliable, volatile, keep-last 32
  kEvent,         // EpisodeRequest, EpisodeResult: reliable, volatile, keep-last 256
  kStatistics,    // Statistics: reliable, volatile, keep-last 8
  kParameters,    // ParameterChunk: reliable, volatile, keep-last 1024
};

enum class Reliability { kReliable, kBestEffort };
enum class Durability { kVolatile, kTransientLocal };  // always set explicitly on both vendors

struct TopicQos {
  Reliability reliability = Reliability::kReliable;
  Durability durability = Durability::kVolatile;
  int depth = 16;  // keep-last history depth (per instance for keyed topics)
  // Instances a reader or writer keeps (keyed topics: one per component index), so that a peer
  // inventing keys cannot grow a reader's history without bound; the same on both vendors. A
  // keyed reader takes only keys below it (a vendor content filter), so that invented keys do
  // not take the instances real components need.
  int max_instances = static_cast<int>(kMaxComponents);
  // AUTOMATIC liveliness lease, offered by writers and requested by readers. A writer whose
  // process dies is reported not alive after about this long. Fast DDS writers assert it every
  // lease/4 (its default announcement period is infinite).
  std::chrono::milliseconds liveliness_lease{1000};
  // Fast DDS reliable writers repeat a heartbeat this often while samples are unacknowledged,
  // which bounds how long a lost packet stays lost (Fast DDS's default is 3 s). Cyclone DDS
  // writers use their own adaptive heartbeat (about 0.1 s), not this value.
  std::chrono::milliseconds heartbeat_period{50};
  // How long a reliable write may block when the history is full of unacknowledged samples.
  std::chrono::milliseconds max_blocking{100};
};

TopicQos qos_for(TopicKind kind);

const char* to_string(TopicKind kind);

}  // namespace fdp::transport
