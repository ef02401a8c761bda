#include "transport/qos.h"

namespace fdp::transport {

TopicQos qos_for(TopicKind kind) {
  TopicQos q;
  q.reliability = Reliability::kReliable;
  q.durability = Durability::kVolatile;
  switch (kind) {
    case TopicKind::kRequest:
      q.depth = 64;
      break;
    case TopicKind::kReply:
      q.depth = 256;
      break;
    case TopicKind::kAnnouncement:
      q.durability = Durability::kTransientLocal;
      q.depth = 1;
      break;
    case TopicKind::kControl:
      q.depth = 32;
      break;
    case TopicKind::kEvent:
      q.depth = 256;
      break;
    case TopicKind::kStatistics:
      q.depth = 8;
      break;
    case TopicKind::kParameters:
      q.depth = 1024;
      q.max_blocking = std::chrono::milliseconds(1000);
      break;
  }
  return q;
}

const char* to_string(TopicKind kind) {
  switch (kind) {
    case TopicKind::kRequest:
      return "request";
    case TopicKind::kReply:
      return "reply";
    case TopicKind::kAnnouncement:
      return "announcement";
    case TopicKind::kControl:
      return "control";
    case TopicKind::kEvent:
      return "event";
    case TopicKind::kStatistics:
      return "statistics";
    case TopicKind::kParameters:
      return "parameters";
  }
  return "?";
}

}  // namespace fdp::transport
