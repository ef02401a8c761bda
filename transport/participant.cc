#include "transport/participant.h"
#include "transport/security.h"

#include <arpa/inet.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include "common/log.h"
#include "common/log_limit.h"
#include "common/paths.h"
#include "transport/detail/backends.h"

#ifndef FDP_DDS_PROFILE_DIR
#define FDP_DDS_PROFILE_DIR "deploy/dds"
#endif

namespace fdp::transport {

namespace detail {
void vendor_log(Vendor vendor, spdlog::level::level_enum level, const std::string& line) {
  auto log = fdp::log::get("transport");
  if (!log->should_log(level)) return;
  const char* name = to_string(vendor);
  if (level < spdlog::level::warn) {
    log->log(level, "{} {}", name, line);
    return;
  }
  static fdp::log::Limit limits[2] = {fdp::log::Limit(20), fdp::log::Limit(20)};
  const auto left_out = limits[vendor == Vendor::kFastDds ? 0 : 1].admit();
  if (!left_out) return;
  if (*left_out > 0) {
    log->log(level, "{} {} ({} earlier {} lines left out)", name, line, *left_out, name);
  } else {
    log->log(level, "{} {}", name, line);
  }
}
}  // namespace detail

void throw_middleware_error(const char* vendor, const std::string& operation,
                            const std::string& context, int code, const std::string& code_name) {
  auto msg = fmt::format("{} {} failed ({} {}): {}", vendor, operation, code, code_name, context);
  fdp::log::get("transport")->error("{}", msg);
  throw TransportError(msg);
}

const char* type_name(MessageType type) {
  switch (type) {
#define FDP_CASE(NAME)       \
  case MessageType::k##NAME: \
    return MessageTraits<NAME>::kTypeName;
    FDP_CASE(ActionRequest)
    FDP_CASE(ActionReply)
    FDP_CASE(ScoreRequest)
    FDP_CASE(ScoreReply)
    FDP_CASE(ComponentAnnouncement)
    FDP_CASE(ControlCommand)
    FDP_CASE(EpisodeRequest)
    FDP_CASE(EpisodeResult)
    FDP_CASE(Statistics)
    FDP_CASE(ParameterChunk)
#undef FDP_CASE
    case MessageType::kCount:
      break;
  }
  return "?";
}

std::shared_ptr<Participant> make_participant(Vendor vendor, int domain,
                                              const ParticipantOptions& options) {
  if (domain < 0 || domain > 232) {
    fail("DDS domain id {} out of range (0..232: RTPS port mapping)", domain);
  }
  if (options.participant_lease.count() <= 0) {
    fail("participant lease must be positive, got {} ms", options.participant_lease.count());
  }
  // Fails closed before any vendor code runs: a named missing file, never a plain participant.
  if (!options.security_dir.empty()) {
    security_files(options.security_dir, options.security_role);
    if (domain > kMaxSecureDomain) {
      fail("--secure {}: domain {} is beyond 0..{}, the domains secure graphs use",
           options.security_dir, domain, kMaxSecureDomain);
    }
  }
  switch (vendor) {
    case Vendor::kFastDds:
      return detail::make_fastdds_participant(domain, options);
    case Vendor::kCycloneDds:
      return detail::make_cyclonedds_participant(domain, options);
  }
  fail("unknown vendor {}", static_cast<int>(vendor));
}

namespace detail {

bool poll_until(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

std::string profile_dir(const ParticipantOptions& options) {
  if (!options.profile_dir.empty()) return options.profile_dir;
  return paths::data_dir("FDP_DDS_PROFILE_DIR", "dds", FDP_DDS_PROFILE_DIR);
}

namespace {

void replace_all(std::string& text, const std::string& from, const std::string& to) {
  for (size_t pos = text.find(from); pos != std::string::npos; pos = text.find(from, pos)) {
    text.replace(pos, from.size(), to);
    pos += to.size();
  }
}

bool is_ipv4(const std::string& s) {
  in_addr a;
  return inet_pton(AF_INET, s.c_str(), &a) == 1;
}

}  // namespace

std::string load_profile(Vendor vendor, const ParticipantOptions& options,
                         const std::string& profile_name) {
  const char* variant = options.profile == Profile::kLoopback ? "loopback" : "multi_interface";
  const std::string path =
      fmt::format("{}/{}_{}.xml", profile_dir(options), to_string(vendor), variant);
  std::ifstream in(path);
  if (!in) {
    fail(
        "DDS profile {} cannot be read (set FDP_DDS_PROFILE_DIR or ParticipantOptions::"
        "profile_dir to the folder holding deploy/dds/*.xml)",
        path);
  }
  std::stringstream ss;
  ss << in.rdbuf();
  std::string xml = ss.str();
  // Cyclone DDS takes text that is not XML for a file name, and its error would not name ours.
  if (const auto first = xml.find_first_not_of(" \t\r\n");
      first == std::string::npos || xml[first] != '<') {
    fail("DDS profile {}: not an XML document (it starts with '{}')", path,
         first == std::string::npos ? "" : xml.substr(first, 20));
  }
  replace_all(xml, "@FDP_PROFILE@", profile_name);

  std::string fast_whitelist, fast_peers, cyclone_interfaces, cyclone_peers;
  for (const auto& itf : options.interfaces) {
    if (!is_ipv4(itf)) {
      if (vendor == Vendor::kFastDds) {
        fail("DDS profile {}: Fast DDS interface '{}' must be an IPv4 address", path, itf);
      }
      cyclone_interfaces += fmt::format("<NetworkInterface name=\"{}\"/>", itf);
    } else {
      cyclone_interfaces += fmt::format("<NetworkInterface address=\"{}\"/>", itf);
    }
    fast_whitelist += fmt::format("<address>{}</address>", itf);
  }
  if (!fast_whitelist.empty()) {
    fast_whitelist = "<interfaceWhiteList>" + fast_whitelist + "</interfaceWhiteList>";
  }
  if (cyclone_interfaces.empty()) cyclone_interfaces = "<NetworkInterface autodetermine=\"true\"/>";
  for (const auto& peer : options.peers) {
    if (!is_ipv4(peer)) fail("DDS profile {}: peer '{}' must be an IPv4 address", path, peer);
    fast_peers += fmt::format("<locator><udpv4><address>{}</address></udpv4></locator>", peer);
    cyclone_peers += fmt::format("<Peer address=\"{}\"/>", peer);
  }
  if (!fast_peers.empty()) {
    // Listing peers replaces Fast DDS's default multicast initial peer: keep it.
    fast_peers = "<initialPeersList>" + fast_peers +
                 "<locator><udpv4><address>239.255.0.1</address></udpv4></locator>"
                 "</initialPeersList>";
  }
  replace_all(xml, "@FDP_FAST_WHITELIST@", fast_whitelist);
  replace_all(xml, "@FDP_FAST_PEERS@", fast_peers);
  replace_all(xml, "@FDP_CYCLONE_INTERFACES@", cyclone_interfaces);
  replace_all(xml, "@FDP_CYCLONE_PEERS@", cyclone_peers);
  // With unicast peers Cyclone needs no multicast, and its multicast traffic makes Debian's
  // Fast DDS 2.9.1 (statistics on, assertions on) abort in OutputTrafficManager
  // (eProsima/Fast-DDS#3285) in mixed-vendor graphs. Without peers, discovery needs it.
  replace_all(xml, "@FDP_CYCLONE_MULTICAST@", options.peers.empty() ? "true" : "false");
  fdp::log::get("transport")->debug("{} profile {} ({})", to_string(vendor), path, profile_name);
  return xml;
}

}  // namespace detail
}  // namespace fdp::transport
