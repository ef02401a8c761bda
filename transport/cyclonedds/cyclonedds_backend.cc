// Cyclone DDS 0.10 backend (C API). Vendor types and return codes stay in this file.
#include <dds/dds.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <map>
#include <mutex>
#include <type_traits>

#include "common/log.h"
#include "fdp.h"  // idlc output (fdp_msg_*)
#include "transport/detail/backends.h"
#include "transport/detail/fields.h"
#include "transport/detail/reader_core.h"
#include "transport/security.h"

namespace fdp::transport {
namespace detail {
namespace {

// The choke point for Cyclone return codes: negative is an error.
dds_return_t check(dds_return_t rc, const std::string& operation, const std::string& context) {
  if (rc >= 0) return rc;
  throw_middleware_error("cyclonedds", operation, context, rc, dds_strretcode(rc));
}

// Routes Cyclone's own log (stderr by default) to the "transport" spdlog logger.
void cyclone_log_sink(void*, const dds_log_data_t* d) {
  std::string msg(d->message, d->size);
  while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
  if (d->priority & (DDS_LC_FATAL | DDS_LC_ERROR)) {
    vendor_log(Vendor::kCycloneDds, spdlog::level::err, msg);
  } else if (d->priority & DDS_LC_WARNING) {
    vendor_log(Vendor::kCycloneDds, spdlog::level::warn, msg);
    // What this warning means in an fdp graph, once per process.
    static std::once_flag hint;
    if (msg.find("Failed to convert octet sequence to ASN1 integer") != std::string::npos) {
      std::call_once(hint, [&] {
        fdp::log::get("transport")
            ->error(
                "cyclonedds: a Fast DDS peer failed the secure handshake: Fast DDS 2.9 and "
                "Cyclone DDS 0.10 encode the key agreement differently (eProsima/Fast-DDS#3802), "
                "so a secure graph must use one vendor");
      });
    }
  } else {
    vendor_log(Vendor::kCycloneDds, spdlog::level::debug, msg);
  }
}

void route_cyclone_log_once() {
  static std::once_flag once;
  std::call_once(once, [] { dds_set_log_sink(&cyclone_log_sink, nullptr); });
}

// ---- conversions ------------------------------------------------------------------------
// Writing borrows the plain struct's memory (dds_write serializes before returning); only
// sequences of strings need pointer arrays, kept in Scratch for the duration of the call.
struct Scratch {
  std::deque<std::vector<char*>> string_arrays;
};

template <typename D, typename S>
std::enable_if_t<std::is_arithmetic_v<D> && (std::is_arithmetic_v<S> || std::is_enum_v<S>)> cput(
    D& d, const S& s, Scratch&) {
  d = static_cast<D>(s);
}
inline void cput(char*& d, const std::string& s, Scratch&) { d = const_cast<char*>(s.c_str()); }
template <typename Seq, typename E>
auto cput(Seq& d, const std::vector<E>& v, Scratch&) -> decltype(d._buffer, void()) {
  static_assert(std::is_same_v<std::remove_pointer_t<decltype(d._buffer)>, E>,
                "IDL sequence element type differs from the plain struct's");
  d._maximum = d._length = static_cast<uint32_t>(v.size());
  d._buffer = const_cast<E*>(v.data());
  d._release = false;
}
inline void cput(dds_sequence_string& d, const std::vector<std::string>& v, Scratch& s) {
  auto& arr = s.string_arrays.emplace_back();
  for (const auto& x : v) arr.push_back(const_cast<char*>(x.c_str()));
  d._maximum = d._length = static_cast<uint32_t>(arr.size());
  d._buffer = arr.data();
  d._release = false;
}

template <typename D, typename S>
std::enable_if_t<(std::is_arithmetic_v<D> || std::is_enum_v<D>)&&std::is_arithmetic_v<S>> cget(
    D& d, const S& s) {
  d = static_cast<D>(s);
}
inline void cget(std::string& d, const char* s) { d = s ? s : ""; }
template <typename E, typename Seq>
auto cget(std::vector<E>& d, const Seq& s) -> decltype(s._buffer, void()) {
  static_assert(std::is_same_v<std::remove_pointer_t<decltype(s._buffer)>, E>,
                "IDL sequence element type differs from the plain struct's");
  if (s._length == 0 || !s._buffer) {
    d.clear();
  } else {
    d.assign(s._buffer, s._buffer + s._length);
  }
}
inline void cget(std::vector<std::string>& d, const dds_sequence_string& s) {
  d.clear();
  for (uint32_t i = 0; i < s._length; ++i) d.emplace_back(s._buffer[i] ? s._buffer[i] : "");
}

template <typename Plain>
struct Gen;
#define FDP_GEN(NAME)                                                                              \
  template <>                                                                                      \
  struct Gen<NAME> {                                                                               \
    using Type = fdp_msg_##NAME;                                                                   \
    static const dds_topic_descriptor_t* desc() { return &fdp_msg_##NAME##_desc; }                 \
  };                                                                                               \
  void to_vendor(const NAME& p, fdp_msg_##NAME& c, Scratch& scratch) { FDP_FIELDS_##NAME(FDP_TO) } \
  void from_vendor(const fdp_msg_##NAME& c, NAME& p) { FDP_FIELDS_##NAME(FDP_FROM) }
#define FDP_TO(f) cput(c.f, p.f, scratch);
#define FDP_FROM(f) cget(p.f, c.f);
FDP_FOR_EACH_MESSAGE(FDP_GEN)
#undef FDP_GEN
#undef FDP_TO
#undef FDP_FROM

dds_duration_t to_dds(std::chrono::nanoseconds d) {
  return d.count() > 0 ? static_cast<dds_duration_t>(d.count()) : DDS_INFINITY;
}

// RAII for dds_qos_t / dds_listener_t.
struct Qos {
  dds_qos_t* q = dds_create_qos();
  ~Qos() { dds_delete_qos(q); }
};
struct Listener {
  dds_listener_t* l;
  explicit Listener(void* arg) : l(dds_create_listener(arg)) {}
  ~Listener() { dds_delete_listener(l); }
};

void apply_qos(dds_qos_t* q, const TopicQos& t) {
  dds_qset_reliability(q,
                       t.reliability == Reliability::kReliable ? DDS_RELIABILITY_RELIABLE
                                                               : DDS_RELIABILITY_BEST_EFFORT,
                       to_dds(t.max_blocking));
  dds_qset_durability(q, t.durability == Durability::kTransientLocal
                             ? DDS_DURABILITY_TRANSIENT_LOCAL
                             : DDS_DURABILITY_VOLATILE);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, t.depth);
  dds_qset_resource_limits(q, t.depth * t.max_instances, t.max_instances, t.depth);
  dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, to_dds(t.liveliness_lease));
}

// Domains are created once per process with our configuration and shared by participants.
// Cyclone DDS keeps one security configuration per domain and process: every participant of a
// domain gets the first one's identity and permissions, and a plain participant cannot join a
// secure domain. `identity` (empty: plain) says which one a domain has; another is refused.
class Domains {
 public:
  static Domains& get() {
    static Domains d;
    return d;
  }
  void acquire(int domain, const std::string& xml, const std::string& identity) {
    route_cyclone_log_once();
    std::lock_guard<std::mutex> lock(mutex_);
    auto& e = domains_[domain];
    if (e.count > 0 && e.identity != identity) {
      const auto what = [](const std::string& id) {
        return id.empty() ? std::string("without security") : "secure as " + id;
      };
      fail(
          "cyclonedds: domain {} already has a participant {} in this process, this one would be "
          "{}; Cyclone DDS takes one identity per domain and process (use one role per process, "
          "or Fast DDS)",
          domain, what(e.identity), what(identity));
    }
    if (e.count++ > 0) {
      if (e.xml != xml) {
        fdp::log::get("transport")
            ->warn(
                "cyclonedds: domain {} already configured in this process with another profile; "
                "keeping the first",
                domain);
      }
      return;
    }
    e.xml = xml;
    e.identity = identity;
    dds_entity_t h = dds_create_domain(static_cast<dds_domainid_t>(domain), xml.c_str());
    if (h == DDS_RETCODE_PRECONDITION_NOT_MET) {
      fdp::log::get("transport")
          ->warn("cyclonedds: domain {} existed before fdp configured it", domain);
      h = 0;
    } else if (h < 0) {
      domains_.erase(domain);
      check(h, "dds_create_domain", fmt::format("domain {}", domain));
    }
    e.handle = h;
  }
  void release(int domain) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = domains_.find(domain);
    if (it == domains_.end()) return;
    if (--it->second.count == 0) {
      if (it->second.handle > 0) dds_delete(it->second.handle);
      domains_.erase(it);
    }
  }

 private:
  struct Entry {
    dds_entity_t handle = 0;
    int count = 0;
    std::string xml;
    std::string identity;
  };
  std::mutex mutex_;
  std::map<int, Entry> domains_;
};

// The builtin DDS-Security plugins (Debian keeps them in libddsc0debian/; FDP_CYCLONE_SECURITY_DIR
// overrides) on the files of transport/security.h, as participant QoS properties.
void add_security(dds_qos_t* q, const SecurityFiles& f) {
  const char* env = std::getenv("FDP_CYCLONE_SECURITY_DIR");
  const std::string lib_dir = env && *env ? env : FDP_CYCLONE_SECURITY_DIR;
  const struct {
    const char* plugin;
    const char* library;
    const char* init;
    const char* finalize;
  } plugins[] = {
      {"auth", "libdds_security_auth.so", "init_authentication", "finalize_authentication"},
      {"access", "libdds_security_ac.so", "init_access_control", "finalize_access_control"},
      {"crypto", "libdds_security_crypto.so", "init_crypto", "finalize_crypto"},
  };
  for (const auto& p : plugins) {
    const std::string path = lib_dir + "/" + p.library;
    if (access(path.c_str(), R_OK) != 0) {
      fail("cyclonedds: security plugin {} not found (set FDP_CYCLONE_SECURITY_DIR)", path);
    }
    const std::string prefix = std::string("dds.sec.") + p.plugin + ".library.";
    dds_qset_prop(q, (prefix + "path").c_str(), path.c_str());
    dds_qset_prop(q, (prefix + "init").c_str(), p.init);
    dds_qset_prop(q, (prefix + "finalize").c_str(), p.finalize);
  }
  const auto file_uri = [](const std::string& path) { return "file:" + path; };
  dds_qset_prop(q, "dds.sec.auth.identity_ca", file_uri(f.identity_ca).c_str());
  dds_qset_prop(q, "dds.sec.auth.identity_certificate", file_uri(f.certificate).c_str());
  dds_qset_prop(q, "dds.sec.auth.private_key", file_uri(f.private_key).c_str());
  dds_qset_prop(q, "dds.sec.access.permissions_ca", file_uri(f.permissions_ca).c_str());
  dds_qset_prop(q, "dds.sec.access.governance", file_uri(f.governance).c_str());
  dds_qset_prop(q, "dds.sec.access.permissions", file_uri(f.permissions).c_str());
}

class CycloneParticipant : public Participant {
 public:
  CycloneParticipant(int domain, const ParticipantOptions& options)
      : domain_(domain), options_(options) {}
  ~CycloneParticipant() override {
    if (participant_ > 0) dds_delete(participant_);
    if (acquired_) Domains::get().release(domain_);
  }
  void init() {
    const std::string identity =
        options_.security_dir.empty()
            ? ""
            : "'" + options_.security_role + "' (" + options_.security_dir + ")";
    Domains::get().acquire(domain_, load_profile(Vendor::kCycloneDds, options_, "fdp"), identity);
    acquired_ = true;
    Qos q;
    dds_qset_entity_name(q.q, options_.name.c_str());
    // Cyclone takes the participant lease from the participant's liveliness QoS.
    dds_qset_liveliness(q.q, DDS_LIVELINESS_AUTOMATIC, to_dds(options_.participant_lease));
    if (!options_.security_dir.empty()) {
      add_security(q.q, security_files(options_.security_dir, options_.security_role));
    }
    participant_ = check(dds_create_participant(static_cast<dds_domainid_t>(domain_), q.q, nullptr),
                         "dds_create_participant", context(""));
    Qos pq;
    if (!options_.partition.empty()) dds_qset_partition1(pq.q, options_.partition.c_str());
    publisher_ = check(dds_create_publisher(participant_, pq.q, nullptr), "dds_create_publisher",
                       context(""));
    subscriber_ = check(dds_create_subscriber(participant_, pq.q, nullptr), "dds_create_subscriber",
                        context(""));
  }

  Vendor vendor() const override { return Vendor::kCycloneDds; }
  int domain() const override { return domain_; }
  const ParticipantOptions& options() const override { return options_; }
  dds_entity_t raw() const { return participant_; }
  dds_entity_t publisher() const { return publisher_; }
  dds_entity_t subscriber() const { return subscriber_; }
  std::string context(const std::string& topic) const {
    return fmt::format("domain {} participant '{}' topic '{}'{}", domain_, options_.name, topic,
                       security_context(options_));
  }
  dds_entity_t topic(const std::string& name, const dds_topic_descriptor_t* desc) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (auto it = topics_.find(name); it != topics_.end()) {
      if (it->second.second != desc) {
        fail("topic '{}' already has type {}, cannot open it as {}", name,
             it->second.second->m_typename, desc->m_typename);
      }
      return it->second.first;
    }
    dds_entity_t t = check(dds_create_topic(participant_, desc, name.c_str(), nullptr, nullptr),
                           "dds_create_topic", context(name));
    topics_[name] = {t, desc};
    return t;
  }
  std::shared_ptr<CycloneParticipant> self() {
    return std::static_pointer_cast<CycloneParticipant>(shared_from_this());
  }

 protected:
  std::shared_ptr<WriterBase> make_writer(MessageType type, const std::string& topic,
                                          const TopicQos& qos, WriterHooks hooks) override;
  std::shared_ptr<ReaderBase> make_reader(MessageType type, const std::string& topic,
                                          const TopicQos& qos, ReaderHooks hooks) override;

 private:
  int domain_;
  ParticipantOptions options_;
  bool acquired_ = false;
  dds_entity_t participant_ = 0;
  dds_entity_t publisher_ = 0;
  dds_entity_t subscriber_ = 0;
  std::mutex mutex_;
  std::map<std::string, std::pair<dds_entity_t, const dds_topic_descriptor_t*>> topics_;
};

// ---- writer -----------------------------------------------------------------------------
template <typename Plain>
class CycloneWriter : public WriterBase {
  using C = typename Gen<Plain>::Type;

 public:
  CycloneWriter(std::shared_ptr<CycloneParticipant> p, const std::string& topic,
                const TopicQos& qos, WriterHooks hooks)
      : participant_(std::move(p)), topic_(topic), hooks_(std::move(hooks)) {
    ctx_ = participant_->context(topic_);
    dds_entity_t t = participant_->topic(topic_, Gen<Plain>::desc());
    Qos q;
    apply_qos(q.q, qos);
    Listener l(this);
    dds_lset_publication_matched_arg(l.l, &CycloneWriter::on_matched, this, true);
    writer_ =
        check(dds_create_writer(participant_->publisher(), t, q.q, l.l), "dds_create_writer", ctx_);
  }
  ~CycloneWriter() override { dds_delete(writer_); }

  void write(const void* sample) override {
    C c{};
    Scratch s;
    to_vendor(*static_cast<const Plain*>(sample), c, s);
    check(dds_write(writer_, &c), "dds_write", ctx_);
  }
  void dispose(const void* sample) override {
    C c{};
    Scratch s;
    to_vendor(*static_cast<const Plain*>(sample), c, s);
    // writedispose sends the whole sample flagged "disposed" rather than a key-only payload:
    // Fast DDS 2.9 takes a key-only payload of <= 16 bytes (encapsulation header included) as
    // the instance handle and so disposed the wrong instance.
    check(dds_writedispose(writer_, &c), "dds_writedispose", ctx_);
  }
  void unregister(const void* sample) override {
    C c{};
    Scratch s;
    to_vendor(*static_cast<const Plain*>(sample), c, s);
    check(dds_unregister_instance(writer_, &c), "dds_unregister_instance", ctx_);
  }
  MatchEvent matched() const override {
    dds_publication_matched_status_t st;
    check(dds_get_publication_matched_status(writer_, &st), "dds_get_publication_matched_status",
          ctx_);
    return {static_cast<int>(st.current_count), st.current_count_change};
  }
  const std::string& topic() const override { return topic_; }

 private:
  static void on_matched(dds_entity_t, const dds_publication_matched_status_t st, void* arg) {
    auto* self = static_cast<CycloneWriter*>(arg);
    if (self->hooks_.on_matched) {
      self->hooks_.on_matched({static_cast<int>(st.current_count), st.current_count_change});
    }
  }

  std::shared_ptr<CycloneParticipant> participant_;
  std::string topic_;
  std::string ctx_;
  WriterHooks hooks_;
  dds_entity_t writer_ = 0;
};

// ---- reader -----------------------------------------------------------------------------
InstanceState to_state(dds_instance_state_t s) {
  if (s == DDS_IST_NOT_ALIVE_DISPOSED) return InstanceState::kDisposed;
  if (s == DDS_IST_NOT_ALIVE_NO_WRITERS) return InstanceState::kNoWriters;
  return InstanceState::kAlive;
}

template <typename Plain>
class CycloneReader : public ReaderCore<Plain> {
  using C = typename Gen<Plain>::Type;

 public:
  CycloneReader(std::shared_ptr<CycloneParticipant> p, const std::string& topic,
                const TopicQos& qos, ReaderHooks hooks)
      : ReaderCore<Plain>(std::move(hooks)), participant_(std::move(p)), topic_(topic) {
    ctx_ = participant_->context(topic_);
    dds_entity_t t = participant_->topic(topic_, Gen<Plain>::desc());
    if constexpr (MessageTraits<Plain>::kKeyed) {
      // Keyed readers take only keys below their max_instances, so that a peer inventing keys
      // cannot fill the instance table before a real component announces (a sample refused for
      // want of an instance is lost); Cyclone applies a topic's filter before a sample takes an
      // instance. A filter belongs to a topic entity, so the reader gets one of its own.
      t = check(dds_create_topic(participant_->raw(), Gen<Plain>::desc(), topic_.c_str(), nullptr,
                                 nullptr),
                "dds_create_topic", ctx_);
      own_topic_ = t;
      key_bound_ = static_cast<uint32_t>(qos.max_instances);
      dds_set_topic_filter_and_arg(t, &CycloneReader::key_below, &key_bound_);
    }
    Qos q;
    apply_qos(q.q, qos);
    Listener l(this);
    dds_lset_data_available_arg(l.l, &CycloneReader::on_data, this, true);
    dds_lset_subscription_matched_arg(l.l, &CycloneReader::on_matched, this, true);
    dds_lset_liveliness_changed_arg(l.l, &CycloneReader::on_liveliness, this, true);
    // Listener calls may come before dds_create_reader returns: they pass the reader in.
    dds_entity_t r = check(dds_create_reader(participant_->subscriber(), t, q.q, l.l),
                           "dds_create_reader", ctx_);
    reader_.store(r);
  }
  ~CycloneReader() override {
    dds_delete(reader_.load());
    if (own_topic_ != 0) dds_delete(own_topic_);
  }

  MatchEvent matched() const override {
    dds_subscription_matched_status_t st;
    check(dds_get_subscription_matched_status(reader_.load(), &st),
          "dds_get_subscription_matched_status", ctx_);
    return {static_cast<int>(st.current_count), st.current_count_change};
  }
  const std::string& topic() const override { return topic_; }

 protected:
  bool vendor_take(Plain& p, SampleInfo& info) override {
    const dds_entity_t reader = reader_.load();
    if (reader == 0) return false;
    void* buf[1] = {nullptr};
    dds_sample_info_t si;
    dds_return_t n = dds_take(reader, buf, &si, 1, 1);
    // A reader being deleted under a listener reports "already deleted": no data.
    if (n == DDS_RETCODE_BAD_PARAMETER || n == DDS_RETCODE_ALREADY_DELETED) return false;
    check(n, "dds_take", ctx_);
    if (n == 0) return false;
    p = Plain{};
    // Invalid samples (instance-state changes) carry the key fields.
    from_vendor(*static_cast<const C*>(buf[0]), p);
    dds_return_loan(reader, buf, n);
    info.valid_data = si.valid_data;
    info.instance_state = to_state(si.instance_state);
    info.publication = si.publication_handle;
    info.source_timestamp_ns = si.source_timestamp;
    return true;
  }

 private:
  // The key of fdp's one keyed type (ComponentAnnouncement) is its component index.
  static bool key_below(const void* sample, void* bound) {
    return static_cast<const C*>(sample)->component_index < *static_cast<const uint32_t*>(bound);
  }
  void adopt(dds_entity_t reader) {
    dds_entity_t expected = 0;
    reader_.compare_exchange_strong(expected, reader);
  }
  static void on_data(dds_entity_t reader, void* arg) {
    auto* self = static_cast<CycloneReader*>(arg);
    self->adopt(reader);
    self->data_available();
  }
  static void on_matched(dds_entity_t reader, const dds_subscription_matched_status_t st,
                         void* arg) {
    auto* self = static_cast<CycloneReader*>(arg);
    self->adopt(reader);
    self->matched_changed({static_cast<int>(st.current_count), st.current_count_change},
                          st.last_publication_handle);
  }
  static void on_liveliness(dds_entity_t, const dds_liveliness_changed_status_t st, void* arg) {
    auto* self = static_cast<CycloneReader*>(arg);
    self->liveliness_changed({static_cast<int>(st.alive_count),
                              static_cast<int>(st.not_alive_count), st.alive_count_change,
                              st.not_alive_count_change, st.last_publication_handle});
  }

  std::shared_ptr<CycloneParticipant> participant_;
  std::string topic_;
  std::string ctx_;
  std::atomic<dds_entity_t> reader_{0};
  dds_entity_t own_topic_ = 0;  // keyed topics: the filtered topic entity
  uint32_t key_bound_ = 0;
};

std::shared_ptr<WriterBase> CycloneParticipant::make_writer(MessageType type,
                                                            const std::string& topic,
                                                            const TopicQos& qos,
                                                            WriterHooks hooks) {
  const std::string name = options_.topic_prefix + topic;
  switch (type) {
#define FDP_CASE(NAME)       \
  case MessageType::k##NAME: \
    return std::make_shared<CycloneWriter<NAME>>(self(), name, qos, std::move(hooks));
    FDP_FOR_EACH_MESSAGE(FDP_CASE)
#undef FDP_CASE
    case MessageType::kCount:
      break;
  }
  fail("unknown message type {}", static_cast<int>(type));
}

std::shared_ptr<ReaderBase> CycloneParticipant::make_reader(MessageType type,
                                                            const std::string& topic,
                                                            const TopicQos& qos,
                                                            ReaderHooks hooks) {
  const std::string name = options_.topic_prefix + topic;
  switch (type) {
#define FDP_CASE(NAME)       \
  case MessageType::k##NAME: \
    return std::make_shared<CycloneReader<NAME>>(self(), name, qos, std::move(hooks));
    FDP_FOR_EACH_MESSAGE(FDP_CASE)
#undef FDP_CASE
    case MessageType::kCount:
      break;
  }
  fail("unknown message type {}", static_cast<int>(type));
}

}  // namespace

void validate_cyclonedds_profile(const ParticipantOptions& options, int scratch_domain) {
  route_cyclone_log_once();
  const std::string xml = load_profile(Vendor::kCycloneDds, options, "fdp");
  dds_entity_t d = dds_create_domain(static_cast<dds_domainid_t>(scratch_domain), xml.c_str());
  check(d, "dds_create_domain", fmt::format("profile check on domain {}", scratch_domain));
  dds_delete(d);
}

std::shared_ptr<Participant> make_cyclonedds_participant(int domain, const ParticipantOptions& o) {
  auto p = std::make_shared<CycloneParticipant>(domain, o);
  p->init();
  return p;
}

}  // namespace detail
}  // namespace fdp::transport
