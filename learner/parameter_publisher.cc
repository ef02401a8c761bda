#include "learner/parameter_publisher.h"

#include "common/log.h"
#include "common/process_info.h"
#include "policy/model.h"
#include "transport/parameter_stream.h"

namespace fdp::learner {
namespace tp = fdp::transport;
namespace {
auto logger() { return log::get("learner"); }
}  // namespace

ParameterPublisher::ParameterPublisher(std::shared_ptr<tp::Participant> participant,
                                       std::optional<tp::ModuleSigner> signer)
    : id_(process::make_id("learner")),
      participant_(std::move(participant)),
      signer_(std::move(signer)) {
  chunks_ = participant_->create_writer<tp::ParameterChunk>();
  tp::ReaderCallbacks<tp::ControlCommand> cb;
  cb.on_data = [this](const tp::ControlCommand& c, const tp::SampleInfo& info) {
    if (!info.valid_data) return;
    if (c.command != tp::Command::kFreeze && c.command != tp::Command::kUnfreeze) return;
    if (!c.target_id.empty() && c.target_id != id_) return;
    std::lock_guard<std::mutex> lock(mutex_);
    commands_.push_back(c);
  };
  control_ = participant_->create_reader<tp::ControlCommand>(cb);
}

bool ParameterPublisher::wait_for_subscribers(int n, std::chrono::milliseconds timeout) {
  return chunks_.wait_for_matched(n, timeout);
}

void ParameterPublisher::send(const policy::checkpoint::Module& m) {
  const int32_t component = static_cast<int32_t>(policy::component_of_module(m.name));
  const std::string bytes = policy::checkpoint::encode_module(m);
  const std::vector<uint8_t> signature =
      signer_ ? signer_->sign(m.name, component, m.param_version, bytes) : std::vector<uint8_t>{};
  for (const auto& c : tp::make_chunks(m.name, component, m.param_version, bytes,
                                       tp::kDefaultChunkBytes, signature)) {
    chunks_.write(c);
  }
  sent_[m.name] = m.param_version;
}

std::vector<std::string> ParameterPublisher::publish(policy::Policy& policy) {
  std::vector<tp::ControlCommand> commands;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    commands.swap(commands_);
  }
  for (const auto& c : commands) {
    const bool freeze = c.command == tp::Command::kFreeze;
    if (c.component_index < 0 || c.component_index >= policy.num_components()) {
      logger()->warn("{}: {} from {} names component {}, the policy has {}", id_,
                     freeze ? "freeze" : "unfreeze", c.sender_id, c.component_index,
                     policy.num_components());
      continue;
    }
    policy.set_component_frozen(c.component_index, freeze);
    logger()->info("{}: component {} {} (command from {})", id_, c.component_index,
                   freeze ? "frozen: no more training or updates" : "unfrozen", c.sender_id);
  }
  std::vector<std::string> sent;
  for (const auto& name : policy.module_names()) {
    auto m = policy.inference_module(name);
    if (m.frozen) continue;
    auto it = sent_.find(name);
    if (it != sent_.end() && it->second == m.param_version) continue;
    send(m);
    sent.push_back(name);
  }
  return sent;
}

std::function<void(policy::Policy&, int64_t)> publishing_hook(ParameterPublisher& publisher,
                                                              int64_t every, int64_t last) {
  return [&publisher, every, last, waited = false](policy::Policy& p, int64_t done) mutable {
    if (done % every != 0 && done != last) return;
    auto log = log::get("learner");
    if (!waited && !publisher.wait_for_subscribers(1, std::chrono::seconds(3)))
      log->warn("--publish: no actor or router is listening yet (domain {})", publisher.domain());
    waited = true;
    auto sent = publisher.publish(p);
    if (!sent.empty())
      log->info("step {}: published {}", done, fmt::format("{}", fmt::join(sent, ", ")));
  };
}

}  // namespace fdp::learner
