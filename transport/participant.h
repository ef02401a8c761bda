#pragma once
// fdp's DDS transport: one interface, two backends (Fast DDS C++ API, Cyclone DDS C API) chosen
// at run time. Application code sees only the plain structs of transport/messages.h.
//
//   namespace tp = fdp::transport;
//   tp::ParticipantOptions o;
//   o.name = "router";
//   auto p = tp::make_participant(tp::vendor_from_args(argc, argv), /*domain=*/7, o);
//   auto w = p->create_writer<tp::ScoreRequest>();        // default topic and QoS
//   tp::ReaderCallbacks<tp::ScoreReply> cb;
//   cb.on_data = [](const tp::ScoreReply& m, const tp::SampleInfo& info) { ... };
//   auto r = p->create_reader<tp::ScoreReply>(cb);
//   w.wait_for_matched(1, std::chrono::seconds(2));
//   w.write(request);
//
// Threading: writers and readers are thread-safe. Callbacks run on middleware threads (on_data
// possibly on two at once: data, and instance-state samples for a lost writer), must be short,
// may write through writers, and must not destroy the endpoint that called them.
// Without on_data, samples queue (keep-last depth) for take()/take_wait().
// Errors: middleware failures throw TransportError; bad arguments throw fdp::InputError.
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "transport/detail/endpoint.h"
#include "transport/error.h"
#include "transport/messages.h"
#include "transport/qos.h"
#include "transport/topics.h"
#include "transport/vendor.h"

namespace fdp::transport {

enum class Profile {
  kLoopback,        // deploy/dds/*_loopback.xml: 127.0.0.1 only (default; tests, one host)
  kMultiInterface,  // deploy/dds/*_multi_interface.xml: several interfaces / hosts
};

struct ParticipantOptions {
  std::string name = "fdp";  // participant name (diagnostics)
  // Prepended to every topic name created through this participant ("t3_" + "fdp_score_request")
  // so graphs (and tests) sharing a domain do not hear each other.
  std::string topic_prefix;
  // DDS partition of every publisher and subscriber of this participant (empty: default).
  std::string partition;
  Profile profile = Profile::kLoopback;
  // Profile folder; empty: env FDP_DDS_PROFILE_DIR, else the source tree's deploy/dds.
  std::string profile_dir;
  // kMultiInterface only: interfaces (Fast DDS: IPv4 addresses; Cyclone: names or addresses)
  // and unicast discovery peers (addresses). Empty: all interfaces / multicast only.
  std::vector<std::string> interfaces;
  std::vector<std::string> peers;
  // Participant lease: how long a dead participant's endpoints stay matched. Short for the graph.
  std::chrono::milliseconds participant_lease{2000};
  // Fast DDS only: add the shared-memory transport for Fast<->Fast on one host (stale segments
  // of crashed processes are cleaned at start-up). Off by default: UDP only.
  bool fastdds_shared_memory = false;
  // DDS-Security (transport/security.h): the graph's PKI folder (deploy/security/make_pki.sh)
  // and this process's role, which picks its identity and its permission grant. Empty folder:
  // plain DDS.
  std::string security_dir;
  std::string security_role;
};

template <typename T>
class Writer {
 public:
  Writer() = default;
  explicit Writer(std::shared_ptr<detail::WriterBase> impl) : impl_(std::move(impl)) {}

  void write(const T& sample) { impl_->write(&sample); }
  // Keyed topics only (ComponentAnnouncement): the instance given by the key fields of `key`.
  void dispose(const T& key) {
    static_assert(MessageTraits<T>::kKeyed, "dispose() needs a keyed message type");
    impl_->dispose(&key);
  }
  void unregister(const T& key) {
    static_assert(MessageTraits<T>::kKeyed, "unregister() needs a keyed message type");
    impl_->unregister(&key);
  }
  int matched_count() const { return impl_->matched().current_count; }
  // Polls until at least n readers are matched; false on timeout.
  bool wait_for_matched(int n, std::chrono::milliseconds timeout) const;
  const std::string& topic() const { return impl_->topic(); }
  explicit operator bool() const { return static_cast<bool>(impl_); }

 private:
  std::shared_ptr<detail::WriterBase> impl_;
};

template <typename T>
struct Sample {
  T data;
  SampleInfo info;
};

template <typename T>
struct ReaderCallbacks {
  // Every sample, including instance-state changes (info.instance_state != kAlive; with
  // info.valid_data false only the key fields of `data` are meaningful). Keyed topics: when a
  // writer is lost (liveliness, or unmatched) its orphaned instances arrive as kNoWriters, on
  // both vendors. Set: samples are delivered here, not queued for take().
  std::function<void(const T&, const SampleInfo&)> on_data;
  std::function<void(const MatchEvent&)> on_matched;
  std::function<void(const LivelinessEvent&)> on_liveliness;
};

template <typename T>
class Reader {
 public:
  Reader() = default;
  explicit Reader(std::shared_ptr<detail::ReaderBase> impl) : impl_(std::move(impl)) {}

  // Non-blocking: the oldest queued sample, if any.
  std::optional<Sample<T>> take() {
    Sample<T> s;
    if (!impl_->take(&s.data, &s.info)) return std::nullopt;
    return s;
  }
  // Waits up to `timeout` for a sample.
  std::optional<Sample<T>> take_wait(std::chrono::nanoseconds timeout);
  // Up to `max` queued samples.
  std::vector<Sample<T>> take_all(size_t max = 1024) {
    std::vector<Sample<T>> out;
    while (out.size() < max) {
      auto s = take();
      if (!s) break;
      out.push_back(std::move(*s));
    }
    return out;
  }
  int matched_count() const { return impl_->matched().current_count; }
  // Writers currently alive (liveliness), and not alive.
  LivelinessEvent liveliness() const { return impl_->liveliness(); }
  bool wait_for_matched(int n, std::chrono::milliseconds timeout) const;
  const std::string& topic() const { return impl_->topic(); }
  explicit operator bool() const { return static_cast<bool>(impl_); }

 private:
  std::shared_ptr<detail::ReaderBase> impl_;
};

class Participant : public std::enable_shared_from_this<Participant> {
 public:
  virtual ~Participant() = default;
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  virtual Vendor vendor() const = 0;
  virtual int domain() const = 0;
  virtual const ParticipantOptions& options() const = 0;

  // Topic name defaults to MessageTraits<T>::kDefaultTopic and QoS to qos_for(kind); the
  // participant's topic_prefix is prepended either way.
  template <typename T>
  Writer<T> create_writer(const std::string& topic = MessageTraits<T>::kDefaultTopic,
                          const TopicQos& qos = qos_for(MessageTraits<T>::kKind),
                          std::function<void(const MatchEvent&)> on_matched = {}) {
    return Writer<T>(make_writer(MessageTraits<T>::kType, topic, qos, {std::move(on_matched)}));
  }

  template <typename T>
  Reader<T> create_reader(ReaderCallbacks<T> callbacks = {},
                          const std::string& topic = MessageTraits<T>::kDefaultTopic,
                          const TopicQos& qos = qos_for(MessageTraits<T>::kKind)) {
    detail::ReaderHooks hooks;
    if (callbacks.on_data) {
      hooks.on_data = [cb = std::move(callbacks.on_data)](const void* s, const SampleInfo& i) {
        cb(*static_cast<const T*>(s), i);
      };
    }
    hooks.on_matched = std::move(callbacks.on_matched);
    hooks.on_liveliness = std::move(callbacks.on_liveliness);
    return Reader<T>(make_reader(MessageTraits<T>::kType, topic, qos, std::move(hooks)));
  }

 protected:
  Participant() = default;
  // `topic` is without the prefix; backends add it.
  virtual std::shared_ptr<detail::WriterBase> make_writer(MessageType type,
                                                          const std::string& topic,
                                                          const TopicQos& qos,
                                                          detail::WriterHooks hooks) = 0;
  virtual std::shared_ptr<detail::ReaderBase> make_reader(MessageType type,
                                                          const std::string& topic,
                                                          const TopicQos& qos,
                                                          detail::ReaderHooks hooks) = 0;
};

// Creates a participant on `domain` (0..232) with the vendor's profile from deploy/dds/.
// Throws TransportError if the middleware refuses, fdp::InputError for a bad domain/profile.
std::shared_ptr<Participant> make_participant(Vendor vendor, int domain,
                                              const ParticipantOptions& options = {});

namespace detail {
bool poll_until(const std::function<bool()>& done, std::chrono::milliseconds timeout);
}  // namespace detail

template <typename T>
bool Writer<T>::wait_for_matched(int n, std::chrono::milliseconds timeout) const {
  return detail::poll_until([&] { return matched_count() >= n; }, timeout);
}

template <typename T>
bool Reader<T>::wait_for_matched(int n, std::chrono::milliseconds timeout) const {
  return detail::poll_until([&] { return matched_count() >= n; }, timeout);
}

template <typename T>
std::optional<Sample<T>> Reader<T>::take_wait(std::chrono::nanoseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    if (auto s = take()) return s;
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return std::nullopt;
    impl_->wait_for_data(deadline - now);
  }
}

}  // namespace fdp::transport
