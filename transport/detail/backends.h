#pragma once
// Backend factories and shared helpers (internal to transport/).
#include <memory>
#include <string>

#include "common/log.h"
#include "transport/participant.h"

namespace fdp::transport::detail {

std::shared_ptr<Participant> make_fastdds_participant(int domain, const ParticipantOptions& o);
std::shared_ptr<Participant> make_cyclonedds_participant(int domain, const ParticipantOptions& o);

// The vendor's profile for these options, read from the profile folder with its placeholders
// replaced (@FDP_PROFILE@ -> profile_name, interface and peer lists). Throws fdp::InputError
// naming the file if it cannot be read.
std::string load_profile(Vendor vendor, const ParticipantOptions& options,
                         const std::string& profile_name);

// Loads the vendor's profile for `options` into the middleware without creating a participant
// (Fast DDS: parse the XML and read the participant QoS from it; Cyclone DDS: create and delete
// domain `scratch_domain` with it). Throws TransportError / fdp::InputError if it is refused.
void validate_fastdds_profile(const ParticipantOptions& options);
void validate_cyclonedds_profile(const ParticipantOptions& options, int scratch_domain);

// ", secure as 'actor' (DIR)" when the options ask for DDS-Security, else "": every error of a
// secure participant says which identity it used.
inline std::string security_context(const ParticipantOptions& o) {
  if (o.security_dir.empty()) return "";
  return ", secure as '" + o.security_role + "' (" + o.security_dir + ")";
}

// Writes one line of a vendor's own log to the "transport" logger at `level`. Warnings and
// errors a peer can make a vendor write at will (a malformed packet, a refused sample) are
// admitted 20 a second per vendor; the next line written says how many were left out
// (common/log_limit.h).
void vendor_log(Vendor vendor, spdlog::level::level_enum level, const std::string& line);

// Folder the profiles are read from (options.profile_dir, FDP_DDS_PROFILE_DIR, source tree).
std::string profile_dir(const ParticipantOptions& options);

}  // namespace fdp::transport::detail
