#pragma once
// Type-erased endpoints implemented by each backend. Samples cross this boundary as pointers to
// the plain structs of transport/messages.h; the MessageType given at creation says which.
// Not for application code: use Writer<T> / Reader<T> from transport/participant.h.
#include <chrono>
#include <functional>
#include <string>

#include "transport/qos.h"
#include "transport/topics.h"

namespace fdp::transport {

enum class InstanceState { kAlive, kDisposed, kNoWriters };

// Metadata of a received sample.
struct SampleInfo {
  bool valid_data = true;  // false: an instance-state change only (key fields are set)
  InstanceState instance_state = InstanceState::kAlive;
  // Identifies the writer that sent it, consistently with LivelinessEvent::publication within
  // one reader (a vendor handle; not comparable across processes).
  uint64_t publication = 0;
  int64_t source_timestamp_ns = 0;  // writer's clock
};

// Publication / subscription matched status.
struct MatchEvent {
  int current_count = 0;
  int current_count_change = 0;
};

// Liveliness of the writers matched by a reader.
struct LivelinessEvent {
  int alive_count = 0;
  int not_alive_count = 0;
  int alive_count_change = 0;
  int not_alive_count_change = 0;
  uint64_t publication = 0;  // the writer whose liveliness changed last (see SampleInfo)
};

namespace detail {

struct WriterHooks {
  std::function<void(const MatchEvent&)> on_matched;
};

struct ReaderHooks {
  // Called on a middleware thread with a pointer to the plain struct (valid for the call only).
  std::function<void(const void*, const SampleInfo&)> on_data;
  std::function<void(const MatchEvent&)> on_matched;
  std::function<void(const LivelinessEvent&)> on_liveliness;
};

class WriterBase {
 public:
  virtual ~WriterBase() = default;
  virtual void write(const void* sample) = 0;
  virtual void dispose(const void* sample) = 0;
  virtual void unregister(const void* sample) = 0;
  virtual MatchEvent matched() const = 0;
  virtual const std::string& topic() const = 0;
};

class ReaderBase {
 public:
  virtual ~ReaderBase() = default;
  // Takes one sample into *sample (a plain struct of the reader's type); false if none.
  virtual bool take(void* sample, SampleInfo* info) = 0;
  virtual MatchEvent matched() const = 0;
  virtual LivelinessEvent liveliness() const = 0;
  virtual const std::string& topic() const = 0;
  // Blocks until data may be available or the timeout passes; true if woken by data.
  virtual bool wait_for_data(std::chrono::nanoseconds timeout) = 0;
};

}  // namespace detail
}  // namespace fdp::transport
