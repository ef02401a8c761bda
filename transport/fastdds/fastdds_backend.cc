// Fast DDS 2.9 backend (C++ API). Vendor types and return codes stay in this file.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <dirent.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <atomic>
#include <condition_variable>
#include <cstring>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/ContentFilteredTopic.hpp>
#include <fastdds/dds/topic/IContentFilter.hpp>
#include <fastdds/dds/topic/IContentFilterFactory.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <type_traits>

#include "common/log.h"
#include "fdpPubSubTypes.h"
#include "transport/detail/backends.h"
#include "transport/detail/fields.h"
#include "transport/detail/reader_core.h"
#include "transport/fastdds_shm.h"
#include "transport/security.h"

namespace fdp::transport {
namespace detail {
namespace {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::Duration_t;
using eprosima::fastrtps::types::ReturnCode_t;

const char* rc_name(const ReturnCode_t& rc) {
  switch (rc()) {
    case ReturnCode_t::RETCODE_OK:
      return "OK";
    case ReturnCode_t::RETCODE_ERROR:
      return "ERROR";
    case ReturnCode_t::RETCODE_UNSUPPORTED:
      return "UNSUPPORTED";
    case ReturnCode_t::RETCODE_BAD_PARAMETER:
      return "BAD_PARAMETER";
    case ReturnCode_t::RETCODE_PRECONDITION_NOT_MET:
      return "PRECONDITION_NOT_MET";
    case ReturnCode_t::RETCODE_OUT_OF_RESOURCES:
      return "OUT_OF_RESOURCES";
    case ReturnCode_t::RETCODE_NOT_ENABLED:
      return "NOT_ENABLED";
    case ReturnCode_t::RETCODE_IMMUTABLE_POLICY:
      return "IMMUTABLE_POLICY";
    case ReturnCode_t::RETCODE_INCONSISTENT_POLICY:
      return "INCONSISTENT_POLICY";
    case ReturnCode_t::RETCODE_ALREADY_DELETED:
      return "ALREADY_DELETED";
    case ReturnCode_t::RETCODE_TIMEOUT:
      return "TIMEOUT";
    case ReturnCode_t::RETCODE_NO_DATA:
      return "NO_DATA";
    case ReturnCode_t::RETCODE_ILLEGAL_OPERATION:
      return "ILLEGAL_OPERATION";
    default:
      return "?";
  }
}

// The choke point for Fast DDS return codes.
void check(const ReturnCode_t& rc, const std::string& operation, const std::string& context) {
  if (rc == ReturnCode_t::RETCODE_OK) return;
  throw_middleware_error("fastdds", operation, context, static_cast<int>(rc()), rc_name(rc));
}
template <typename P>
P* check_ptr(P* p, const std::string& operation, const std::string& context) {
  if (!p) throw_middleware_error("fastdds", operation, context, -1, "returned null");
  return p;
}

// Routes Fast DDS's own log (stdout by default) to the "transport" spdlog logger.
class SpdlogConsumer : public dds::LogConsumer {
 public:
  void Consume(const dds::Log::Entry& e) override {
    const char* cat = e.context.category ? e.context.category : "";
    const std::string line = fmt::format("[{}] {}", cat, e.message);
    switch (e.kind) {
      case dds::Log::Error:
        vendor_log(Vendor::kFastDds, spdlog::level::err, line);
        break;
      case dds::Log::Warning:
        // Cyclone writers of keyless topics send a key-only unregister when deleted; Fast DDS
        // ignores it (it drops the writer on unmatch anyway): expected, not worth a warning.
        // "No key material yet": a secure writer's first samples before the peer's keys
        // arrived in the handshake; reliable delivery resends them.
        if (e.message.find("too large key-only data") != std::string::npos ||
            e.message.find("No key material yet") != std::string::npos) {
          vendor_log(Vendor::kFastDds, spdlog::level::debug, line);
        } else {
          vendor_log(Vendor::kFastDds, spdlog::level::warn, line);
        }
        break;
      default:
        vendor_log(Vendor::kFastDds, spdlog::level::debug, line);
    }
  }
};

void route_fastdds_log_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    dds::Log::ClearConsumers();
    dds::Log::RegisterConsumer(std::make_unique<SpdlogConsumer>());
    dds::Log::SetVerbosity(dds::Log::Warning);
  });
}

Duration_t to_duration(std::chrono::nanoseconds d) {
  return Duration_t(static_cast<int32_t>(d.count() / 1000000000),
                    static_cast<uint32_t>(d.count() % 1000000000));
}

// ---- conversions between plain structs and generated types ------------------------------
template <typename D, typename S>
void put(D& d, S&& s) {
  using SD = std::decay_t<S>;
  if constexpr (std::is_enum_v<D> || std::is_enum_v<SD>) {
    d = static_cast<D>(s);
  } else {
    d = std::forward<S>(s);
  }
}

template <typename Plain>
struct Gen;
#define FDP_GEN(NAME)                                                              \
  template <>                                                                      \
  struct Gen<NAME> {                                                               \
    using Type = ::fdp::msg::NAME;                                                 \
    using PubSub = ::fdp::msg::NAME##PubSubType;                                   \
  };                                                                               \
  void to_vendor(const NAME& p, ::fdp::msg::NAME& g) { FDP_FIELDS_##NAME(FDP_TO) } \
  void from_vendor(::fdp::msg::NAME& g, NAME& p) { FDP_FIELDS_##NAME(FDP_FROM) }
#define FDP_TO(f) put(g.f(), p.f);
#define FDP_FROM(f) put(p.f, std::move(g.f()));
FDP_FOR_EACH_MESSAGE(FDP_GEN)
#undef FDP_GEN
#undef FDP_TO
#undef FDP_FROM

// A uint32 stored at p, little-endian or big-endian (CDR names which in its encapsulation).
uint32_t load_u32(const uint8_t* p, bool little_endian) {
  return little_endian
             ? uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24
             : uint32_t(p[3]) | uint32_t(p[2]) << 8 | uint32_t(p[1]) << 16 | uint32_t(p[0]) << 24;
}

// Key fields of an instance from its handle (a key of at most 16 bytes is its own keyhash:
// big-endian CDR). Only ComponentAnnouncement is keyed. A key-only message from Cyclone DDS
// (unregister) reaches Fast DDS 2.9 with the raw serialized key as handle: encapsulation header
// 00 00|00 01, options 00 00, then the key in that endianness; that form is decoded too
// (unambiguous for component indices below 65536).
template <typename Plain>
void key_from_handle(const dds::InstanceHandle_t&, Plain&) {}
template <>
void key_from_handle(const dds::InstanceHandle_t& h, ComponentAnnouncement& p) {
  const bool encapsulated =
      h.value[0] == 0 && (h.value[1] == 0 || h.value[1] == 1) && h.value[2] == 0 && h.value[3] == 0;
  if (encapsulated) {
    p.component_index = load_u32(h.value + 4, h.value[1] == 1);
  } else {
    p.component_index = load_u32(h.value, false);
  }
}

uint64_t handle_id(const dds::InstanceHandle_t& h) {
  // FNV-1a over the 16 bytes (a GUID for publication handles).
  uint64_t x = 1469598103934665603ull;
  for (int i = 0; i < 16; ++i) x = (x ^ h.value[i]) * 1099511628211ull;
  return x;
}

// Keyed readers take only keys below their max_instances, so that a peer inventing keys cannot
// fill a reader's instance table before a real component announces (a sample refused for want
// of an instance is lost). A content filter runs before a sample takes an instance. The key of
// fdp's one keyed type is its first member (ComponentAnnouncement::component_index, uint32), so
// it stands right after the 4-byte encapsulation header of its final-struct CDR, in the
// endianness that header names; the same bytes Fast DDS computes the instance from.
constexpr const char* kKeyBelowFilter = "FDP_KEY_BELOW";
class KeyBelowFilter final : public dds::IContentFilter {
 public:
  explicit KeyBelowFilter(uint32_t bound) : bound_(bound) {}
  bool evaluate(const SerializedPayload& payload, const FilterSampleInfo&,
                const GUID_t&) const override {
    // A dispose or unregister from Fast DDS carries its key in the key hash alone; it is
    // evaluated with an empty payload and passes (it takes no instance the reader lacks).
    if (payload.length < 8) return true;
    return load_u32(payload.data + 4, payload.data[1] & 1) < bound_;
  }

 private:
  uint32_t bound_;
};
class KeyBelowFilterFactory : public dds::IContentFilterFactory {
 public:
  ReturnCode_t create_content_filter(const char*, const char*, const dds::TopicDataType*,
                                     const char*, const ParameterSeq& parameters,
                                     dds::IContentFilter*& filter) override {
    // Also called for a remote reader's filter (writer-side filtering): its parameters are a
    // peer's, checked like any other input.
    if (parameters.length() != 1 || parameters[0] == nullptr) {
      return ReturnCode_t::RETCODE_BAD_PARAMETER;
    }
    char* end = nullptr;
    const unsigned long bound = std::strtoul(parameters[0], &end, 10);
    if (end == parameters[0] || *end != '\0' || bound > UINT32_MAX) {
      return ReturnCode_t::RETCODE_BAD_PARAMETER;
    }
    delete static_cast<KeyBelowFilter*>(filter);
    filter = new KeyBelowFilter(static_cast<uint32_t>(bound));
    return ReturnCode_t::RETCODE_OK;
  }
  ReturnCode_t delete_content_filter(const char*, dds::IContentFilter* filter) override {
    delete static_cast<KeyBelowFilter*>(filter);
    return ReturnCode_t::RETCODE_OK;
  }
};

class FastParticipant;

template <typename Q>
void apply_common_qos(Q& q, const TopicQos& t) {
  q.reliability().kind = t.reliability == Reliability::kReliable ? dds::RELIABLE_RELIABILITY_QOS
                                                                 : dds::BEST_EFFORT_RELIABILITY_QOS;
  q.reliability().max_blocking_time = to_duration(t.max_blocking);
  q.durability().kind = t.durability == Durability::kTransientLocal
                            ? dds::TRANSIENT_LOCAL_DURABILITY_QOS
                            : dds::VOLATILE_DURABILITY_QOS;
  q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = t.depth;
  q.resource_limits().max_samples_per_instance = t.depth;
  q.resource_limits().max_instances = t.max_instances;
  q.resource_limits().max_samples = t.depth * t.max_instances;
  q.resource_limits().allocated_samples = std::min(t.depth, 64);
  q.liveliness().kind = dds::AUTOMATIC_LIVELINESS_QOS;
  if (t.liveliness_lease.count() > 0) {
    q.liveliness().lease_duration = to_duration(t.liveliness_lease);
  } else {
    q.liveliness().lease_duration = eprosima::fastrtps::c_TimeInfinite;
  }
  q.data_sharing().off();
}

// The participant QoS of the profile for these options. The XML is loaded before any default
// QoS is read (DESIGN.md §4); one profile name per distinct profile text.
dds::DomainParticipantQos participant_qos_from_profile(const ParticipantOptions& options) {
  route_fastdds_log_once();
  auto* factory = dds::DomainParticipantFactory::get_instance();
  static std::mutex load_mutex;
  static std::set<std::string> loaded;
  std::string key = fmt::format("{}|{}|{}|{}", int(options.profile), profile_dir(options),
                                fmt::join(options.interfaces, ","), fmt::join(options.peers, ","));
  const std::string profile = fmt::format("fdp_{:016x}", std::hash<std::string>{}(key));
  dds::DomainParticipantQos pqos;
  std::lock_guard<std::mutex> lock(load_mutex);
  if (!loaded.count(profile)) {
    const std::string xml = load_profile(Vendor::kFastDds, options, profile);
    check(factory->load_XML_profiles_string(xml.c_str(), xml.size()), "load_XML_profiles_string",
          profile_dir(options));
    loaded.insert(profile);
  }
  check(factory->get_participant_qos_from_profile(profile, pqos),
        "get_participant_qos_from_profile", profile);
  return pqos;
}

// The builtin DDS-Security plugins on the files of transport/security.h.
void add_security(dds::DomainParticipantQos& pqos, const SecurityFiles& f) {
  // Fast DDS takes "file://" + path (an absolute path gives three slashes).
  const auto file_uri = [](const std::string& path) { return "file://" + path; };
  auto& props = pqos.properties().properties();
  auto add = [&](const char* name, const std::string& value) { props.emplace_back(name, value); };
  add("dds.sec.auth.plugin", "builtin.PKI-DH");
  add("dds.sec.auth.builtin.PKI-DH.identity_ca", file_uri(f.identity_ca));
  add("dds.sec.auth.builtin.PKI-DH.identity_certificate", file_uri(f.certificate));
  add("dds.sec.auth.builtin.PKI-DH.private_key", file_uri(f.private_key));
  add("dds.sec.access.plugin", "builtin.Access-Permissions");
  add("dds.sec.access.builtin.Access-Permissions.permissions_ca", file_uri(f.permissions_ca));
  add("dds.sec.access.builtin.Access-Permissions.governance", file_uri(f.governance));
  add("dds.sec.access.builtin.Access-Permissions.permissions", file_uri(f.permissions));
  add("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

class FastParticipant : public Participant {
 public:
  FastParticipant(int domain, const ParticipantOptions& options)
      : domain_(domain), options_(options) {}
  ~FastParticipant() override;

  void init();
  Vendor vendor() const override { return Vendor::kFastDds; }
  int domain() const override { return domain_; }
  const ParticipantOptions& options() const override { return options_; }

  dds::Topic* topic(const std::string& name, const char* type_name,
                    const std::function<dds::TypeSupport()>& make_type);
  // A reader's own view of `related` that takes only keys below `bound` (see KeyBelowFilter);
  // deleted after its reader with delete_filtered_topic.
  dds::ContentFilteredTopic* filtered_topic(dds::Topic* related, uint32_t bound);
  void delete_filtered_topic(dds::ContentFilteredTopic* t) {
    participant_->delete_contentfilteredtopic(t);
  }
  dds::Publisher* publisher() { return publisher_; }
  dds::Subscriber* subscriber() { return subscriber_; }
  std::string context(const std::string& topic) const {
    return fmt::format("domain {} participant '{}' topic '{}'{}", domain_, options_.name, topic,
                       security_context(options_));
  }
  std::shared_ptr<FastParticipant> self() {
    return std::static_pointer_cast<FastParticipant>(shared_from_this());
  }

 protected:
  std::shared_ptr<WriterBase> make_writer(MessageType type, const std::string& topic,
                                          const TopicQos& qos, WriterHooks hooks) override;
  std::shared_ptr<ReaderBase> make_reader(MessageType type, const std::string& topic,
                                          const TopicQos& qos, ReaderHooks hooks) override;

 private:
  int domain_;
  ParticipantOptions options_;
  dds::DomainParticipant* participant_ = nullptr;
  dds::Publisher* publisher_ = nullptr;
  dds::Subscriber* subscriber_ = nullptr;
  std::mutex mutex_;
  std::map<std::string, dds::Topic*> topics_;
  KeyBelowFilterFactory key_below_factory_;  // outlives participant_ (deleted in the destructor)
  std::atomic<int> filtered_topics_{0};
  std::set<std::string> registered_types_;
};

void FastParticipant::init() {
  route_fastdds_log_once();
  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipantQos pqos = participant_qos_from_profile(options_);
  pqos.name(options_.name);
  auto& disc = pqos.wire_protocol().builtin.discovery_config;
  disc.leaseDuration = to_duration(options_.participant_lease);
  disc.leaseDuration_announcementperiod = to_duration(options_.participant_lease / 4);
  if (options_.fastdds_shared_memory) {
    const int cleaned = clean_fastdds_shared_memory();
    if (cleaned > 0) {
      fdp::log::get("transport")->info("fastdds: removed {} stale shared-memory files", cleaned);
    }
    pqos.transport().user_transports.push_back(
        std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>());
    // The profile lists its UDP locator explicitly, and a participant listens only on the
    // locators listed: it would open a segment but receive nothing through it. With the list
    // empty every transport adds its own default (UDP's on the whitelisted interface); a
    // shared-memory locator must carry Fast DDS's host id, which only the transport knows.
    pqos.wire_protocol().default_unicast_locator_list.clear();
  }
  if (!options_.security_dir.empty()) {
    add_security(pqos, security_files(options_.security_dir, options_.security_role));
  }
  participant_ =
      check_ptr(factory->create_participant(domain_, pqos, nullptr, dds::StatusMask::none()),
                "create_participant", context(""));
  dds::PublisherQos pub_qos = participant_->get_default_publisher_qos();
  dds::SubscriberQos sub_qos = participant_->get_default_subscriber_qos();
  if (!options_.partition.empty()) {
    pub_qos.partition().push_back(options_.partition.c_str());
    sub_qos.partition().push_back(options_.partition.c_str());
  }
  check(participant_->register_content_filter_factory(kKeyBelowFilter, &key_below_factory_),
        "register_content_filter_factory", context(""));
  publisher_ = check_ptr(participant_->create_publisher(pub_qos), "create_publisher", context(""));
  subscriber_ =
      check_ptr(participant_->create_subscriber(sub_qos), "create_subscriber", context(""));
  fdp::log::get("transport")
      ->debug("fastdds participant '{}' on domain {}", options_.name, domain_);
}

FastParticipant::~FastParticipant() {
  if (!participant_) return;
  participant_->delete_contained_entities();
  dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

dds::ContentFilteredTopic* FastParticipant::filtered_topic(dds::Topic* related, uint32_t bound) {
  const std::string name =
      fmt::format("{}/key_below_{}_{}", related->get_name(), bound, filtered_topics_.fetch_add(1));
  return check_ptr(participant_->create_contentfilteredtopic(
                       name, related, "key < %0", {std::to_string(bound)}, kKeyBelowFilter),
                   "create_contentfilteredtopic", context(related->get_name()));
}

dds::Topic* FastParticipant::topic(const std::string& name, const char* type_name,
                                   const std::function<dds::TypeSupport()>& make_type) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto it = topics_.find(name); it != topics_.end()) {
    if (it->second->get_type_name() != type_name) {
      fail("topic '{}' already has type {}, cannot open it as {}", name,
           it->second->get_type_name(), type_name);
    }
    return it->second;
  }
  if (!registered_types_.count(type_name)) {
    dds::TypeSupport ts = make_type();
    check(ts.register_type(participant_), "register_type", context(name));
    registered_types_.insert(type_name);
  }
  auto* t =
      check_ptr(participant_->create_topic(name, type_name, participant_->get_default_topic_qos()),
                "create_topic", context(name));
  topics_[name] = t;
  return t;
}

// ---- writer -----------------------------------------------------------------------------
template <typename Plain>
class FastWriter : public WriterBase, public dds::DataWriterListener {
  using G = typename Gen<Plain>::Type;

 public:
  FastWriter(std::shared_ptr<FastParticipant> p, const std::string& topic, const TopicQos& qos,
             WriterHooks hooks)
      : participant_(std::move(p)), topic_(topic), hooks_(std::move(hooks)) {
    ctx_ = participant_->context(topic_);
    auto* t = participant_->topic(topic_, MessageTraits<Plain>::kTypeName, [] {
      return dds::TypeSupport(new typename Gen<Plain>::PubSub());
    });
    dds::DataWriterQos wq = participant_->publisher()->get_default_datawriter_qos();
    apply_common_qos(wq, qos);
    if (qos.liveliness_lease.count() > 0) {
      wq.liveliness().announcement_period = to_duration(qos.liveliness_lease / 4);
    }
    // Fast DDS's default heartbeat period is 3 s: a lost packet then stays lost for up to 3 s,
    // far past any per-step deadline. Heartbeats are only sent while samples are unacked.
    wq.reliable_writer_qos().times.heartbeatPeriod = to_duration(qos.heartbeat_period);
    // Synchronous: the sample is on the wire when write() returns (lowest latency); Fast DDS
    // 2.9 fragments large samples in this mode too (tested with 192 KiB).
    wq.publish_mode().kind = dds::SYNCHRONOUS_PUBLISH_MODE;
    writer_ = check_ptr(participant_->publisher()->create_datawriter(
                            t, wq, this, dds::StatusMask::publication_matched()),
                        "create_datawriter", ctx_);
  }
  ~FastWriter() override {
    writer_->set_listener(nullptr);
    participant_->publisher()->delete_datawriter(writer_);
  }

  void write(const void* sample) override {
    G g;
    to_vendor(*static_cast<const Plain*>(sample), g);
    if (!writer_->write(&g)) {
      throw_middleware_error("fastdds", "write", ctx_, -1, "write returned false");
    }
  }
  void dispose(const void* sample) override {
    G g;
    to_vendor(*static_cast<const Plain*>(sample), g);
    check(writer_->dispose(&g, dds::HANDLE_NIL), "dispose", ctx_);
  }
  void unregister(const void* sample) override {
    G g;
    to_vendor(*static_cast<const Plain*>(sample), g);
    check(writer_->unregister_instance(&g, dds::HANDLE_NIL), "unregister_instance", ctx_);
  }
  MatchEvent matched() const override {
    dds::PublicationMatchedStatus st;
    check(writer_->get_publication_matched_status(st), "get_publication_matched_status", ctx_);
    return {st.current_count, st.current_count_change};
  }
  const std::string& topic() const override { return topic_; }

  void on_publication_matched(dds::DataWriter*, const dds::PublicationMatchedStatus& st) override {
    if (hooks_.on_matched) hooks_.on_matched({st.current_count, st.current_count_change});
  }

 private:
  std::shared_ptr<FastParticipant> participant_;
  std::string topic_;
  std::string ctx_;
  WriterHooks hooks_;
  dds::DataWriter* writer_ = nullptr;
};

// ---- reader -----------------------------------------------------------------------------
InstanceState to_state(dds::InstanceStateKind k) {
  if (k == dds::NOT_ALIVE_DISPOSED_INSTANCE_STATE) return InstanceState::kDisposed;
  if (k == dds::NOT_ALIVE_NO_WRITERS_INSTANCE_STATE) return InstanceState::kNoWriters;
  return InstanceState::kAlive;
}

template <typename Plain>
class FastReader : public ReaderCore<Plain>, public dds::DataReaderListener {
  using G = typename Gen<Plain>::Type;

 public:
  FastReader(std::shared_ptr<FastParticipant> p, const std::string& topic, const TopicQos& qos,
             ReaderHooks hooks)
      : ReaderCore<Plain>(std::move(hooks)), participant_(std::move(p)), topic_(topic) {
    ctx_ = participant_->context(topic_);
    auto* t = participant_->topic(topic_, MessageTraits<Plain>::kTypeName, [] {
      return dds::TypeSupport(new typename Gen<Plain>::PubSub());
    });
    dds::DataReaderQos rq = participant_->subscriber()->get_default_datareader_qos();
    apply_common_qos(rq, qos);
    auto mask = dds::StatusMask::data_available()
                << dds::StatusMask::subscription_matched() << dds::StatusMask::liveliness_changed();
    dds::TopicDescription* description = t;
    if constexpr (MessageTraits<Plain>::kKeyed) {
      filtered_ = participant_->filtered_topic(t, static_cast<uint32_t>(qos.max_instances));
      description = filtered_;
    }
    // Listener calls may come before create_datareader returns: they pass the reader in.
    dds::DataReader* r =
        check_ptr(participant_->subscriber()->create_datareader(description, rq, this, mask),
                  "create_datareader", ctx_);
    reader_.store(r);
  }
  ~FastReader() override {
    dds::DataReader* r = reader_.load();
    r->set_listener(nullptr);
    participant_->subscriber()->delete_datareader(r);
    if (filtered_) participant_->delete_filtered_topic(filtered_);
  }

  MatchEvent matched() const override {
    dds::SubscriptionMatchedStatus st;
    check(reader_.load()->get_subscription_matched_status(st), "get_subscription_matched_status",
          ctx_);
    return {st.current_count, st.current_count_change};
  }
  const std::string& topic() const override { return topic_; }

  void on_data_available(dds::DataReader* reader) override {
    dds::DataReader* expected = nullptr;
    reader_.compare_exchange_strong(expected, reader);
    this->data_available();
  }
  void on_subscription_matched(dds::DataReader* reader,
                               const dds::SubscriptionMatchedStatus& st) override {
    dds::DataReader* expected = nullptr;
    reader_.compare_exchange_strong(expected, reader);
    this->matched_changed({st.current_count, st.current_count_change},
                          handle_id(st.last_publication_handle));
  }
  void on_liveliness_changed(dds::DataReader*, const dds::LivelinessChangedStatus& st) override {
    this->liveliness_changed({st.alive_count, st.not_alive_count, st.alive_count_change,
                              st.not_alive_count_change, handle_id(st.last_publication_handle)});
  }

 protected:
  bool vendor_take(Plain& p, SampleInfo& info) override {
    dds::DataReader* reader = reader_.load();
    if (!reader) return false;
    G g;
    dds::SampleInfo si;
    auto rc = reader->take_next_sample(&g, &si);
    if (rc == ReturnCode_t::RETCODE_NO_DATA) return false;
    check(rc, "take_next_sample", ctx_);
    if (si.valid_data) {
      from_vendor(g, p);
    } else {
      p = Plain{};
      key_from_handle(si.instance_handle, p);
    }
    info.valid_data = si.valid_data;
    info.instance_state = to_state(si.instance_state);
    info.publication = handle_id(si.publication_handle);
    info.source_timestamp_ns = si.source_timestamp.to_ns();
    return true;
  }

 private:
  std::shared_ptr<FastParticipant> participant_;
  std::string topic_;
  std::string ctx_;
  std::atomic<dds::DataReader*> reader_{nullptr};
  dds::ContentFilteredTopic* filtered_ = nullptr;  // keyed topics
};

std::shared_ptr<WriterBase> FastParticipant::make_writer(MessageType type, const std::string& topic,
                                                         const TopicQos& qos, WriterHooks hooks) {
  const std::string name = options_.topic_prefix + topic;
  switch (type) {
#define FDP_CASE(NAME)       \
  case MessageType::k##NAME: \
    return std::make_shared<FastWriter<NAME>>(self(), name, qos, std::move(hooks));
    FDP_FOR_EACH_MESSAGE(FDP_CASE)
#undef FDP_CASE
    case MessageType::kCount:
      break;
  }
  fail("unknown message type {}", static_cast<int>(type));
}

std::shared_ptr<ReaderBase> FastParticipant::make_reader(MessageType type, const std::string& topic,
                                                         const TopicQos& qos, ReaderHooks hooks) {
  const std::string name = options_.topic_prefix + topic;
  switch (type) {
#define FDP_CASE(NAME)       \
  case MessageType::k##NAME: \
    return std::make_shared<FastReader<NAME>>(self(), name, qos, std::move(hooks));
    FDP_FOR_EACH_MESSAGE(FDP_CASE)
#undef FDP_CASE
    case MessageType::kCount:
      break;
  }
  fail("unknown message type {}", static_cast<int>(type));
}

bool file_locked(const std::string& path) {
  int fd = ::open(path.c_str(), O_RDWR | O_APPEND);
  if (fd < 0) return true;  // cannot tell: leave it
  bool locked = ::flock(fd, LOCK_EX | LOCK_NB) != 0;
  ::close(fd);
  return locked;
}

bool ends_with(const std::string& s, const char* suffix) {
  const size_t n = std::strlen(suffix);
  return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

}  // namespace

void validate_fastdds_profile(const ParticipantOptions& options) {
  auto qos = participant_qos_from_profile(options);
  if (qos.transport().user_transports.empty()) {
    fail("Fast DDS profile for {} defines no transport", profile_dir(options));
  }
}

std::shared_ptr<Participant> make_fastdds_participant(int domain, const ParticipantOptions& o) {
  auto p = std::make_shared<FastParticipant>(domain, o);
  p->init();
  return p;
}

}  // namespace detail

int clean_fastdds_shared_memory(const std::string& shm_dir) {
  // Same rule as `fastdds shm clean`: a segment or port whose lock file ("_el"/"_sl") nobody
  // holds belongs to a dead process.
  DIR* dir = ::opendir(shm_dir.c_str());
  if (!dir) return 0;
  std::vector<std::string> names;
  while (dirent* e = ::readdir(dir)) names.emplace_back(e->d_name);
  ::closedir(dir);
  int removed = 0;
  auto rm = [&](const std::string& name) {
    if (::unlink((shm_dir + "/" + name).c_str()) == 0) ++removed;
  };
  for (const auto& n : names) {
    if (n.rfind("fastrtps_", 0) != 0) continue;
    if (!detail::ends_with(n, "_el") && !detail::ends_with(n, "_sl")) continue;
    if (detail::file_locked(shm_dir + "/" + n)) continue;
    const std::string base = n.substr(0, n.size() - 3);
    rm(n);
    rm(base);
    if (n.rfind("fastrtps_port", 0) == 0) rm("sem." + base + "_mutex");
  }
  return removed;
}

}  // namespace fdp::transport
