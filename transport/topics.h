#pragma once
// Message traits: the wire type name, default topic name and topic kind of each message.
// Participants prefix every topic name with ParticipantOptions::topic_prefix.
#include <cstdint>

#include "transport/messages.h"
#include "transport/qos.h"

namespace fdp::transport {

enum class MessageType : int {
  kActionRequest,
  kActionReply,
  kScoreRequest,
  kScoreReply,
  kComponentAnnouncement,
  kControlCommand,
  kEpisodeRequest,
  kEpisodeResult,
  kStatistics,
  kParameterChunk,
  kCount,
};

const char* type_name(MessageType type);  // "fdp::msg::ActionRequest", ...

template <typename T>
struct MessageTraits;  // specialised below for every message

#define FDP_TRANSPORT_TRAITS(NAME, TOPIC, KIND, KEYED)           \
  template <>                                                    \
  struct MessageTraits<NAME> {                                   \
    static constexpr MessageType kType = MessageType::k##NAME;   \
    static constexpr const char* kTypeName = "fdp::msg::" #NAME; \
    static constexpr const char* kDefaultTopic = TOPIC;          \
    static constexpr TopicKind kKind = TopicKind::KIND;          \
    static constexpr bool kKeyed = KEYED;                        \
  };

FDP_TRANSPORT_TRAITS(ActionRequest, "fdp_action_request", kRequest, false)
FDP_TRANSPORT_TRAITS(ActionReply, "fdp_action_reply", kReply, false)
FDP_TRANSPORT_TRAITS(ScoreRequest, "fdp_score_request", kRequest, false)
FDP_TRANSPORT_TRAITS(ScoreReply, "fdp_score_reply", kReply, false)
FDP_TRANSPORT_TRAITS(ComponentAnnouncement, "fdp_component_announcement", kAnnouncement, true)
FDP_TRANSPORT_TRAITS(ControlCommand, "fdp_control", kControl, false)
FDP_TRANSPORT_TRAITS(EpisodeRequest, "fdp_episode_request", kEvent, false)
FDP_TRANSPORT_TRAITS(EpisodeResult, "fdp_episode_result", kEvent, false)
FDP_TRANSPORT_TRAITS(Statistics, "fdp_statistics", kStatistics, false)
FDP_TRANSPORT_TRAITS(ParameterChunk, "fdp_parameter_chunk", kParameters, false)
#undef FDP_TRANSPORT_TRAITS

}  // namespace fdp::transport
