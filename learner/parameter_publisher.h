#pragma once
// Streams a training policy to a running graph over DDS: every call to publish() sends, for each
// module (encoder, router, component.<i>) whose version moved since it was last sent and which
// is not frozen, its inference weights as ParameterChunks (chunked, hashed, versioned). Also
// listens for ControlCommands: freeze / unfreeze component I stop / restart its training (and
// so its updates). Actors and the router service apply complete, verified versions between
// requests.
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "policy/policy.h"
#include "transport/module_signature.h"
#include "transport/participant.h"

namespace fdp::learner {

class ParameterPublisher {
 public:
  // With `signer`, every version goes out signed (receivers started with --learner-key take
  // only signed versions).
  explicit ParameterPublisher(std::shared_ptr<transport::Participant> participant,
                              std::optional<transport::ModuleSigner> signer = std::nullopt);

  // Applies received freeze/unfreeze commands to `policy`, then publishes what changed.
  // Returns the modules sent.
  std::vector<std::string> publish(policy::Policy& policy);
  // Sends one module regardless of its version (tests, tools).
  void send(const policy::checkpoint::Module& module);
  // Blocks until at least `n` readers of parameter chunks are matched (false on timeout).
  bool wait_for_subscribers(int n, std::chrono::milliseconds timeout);
  const std::string& id() const { return id_; }
  int domain() const { return participant_->domain(); }

 private:
  std::string id_;
  std::shared_ptr<transport::Participant> participant_;
  std::optional<transport::ModuleSigner> signer_;
  transport::Writer<transport::ParameterChunk> chunks_;
  transport::Reader<transport::ControlCommand> control_;
  std::mutex mutex_;
  std::vector<transport::ControlCommand> commands_;  // received, not yet applied
  std::map<std::string, uint64_t> sent_;             // last version sent per module
};

// A training after_step hook (TrainOptions::after_step): publishes what changed every `every`
// steps and at step `last`. Before the first version it waits up to 3 s for a subscriber: the
// parameter topic is volatile, so a version sent before the graph's readers match is lost.
std::function<void(policy::Policy&, int64_t)> publishing_hook(ParameterPublisher& publisher,
                                                              int64_t every, int64_t last);

}  // namespace fdp::learner
