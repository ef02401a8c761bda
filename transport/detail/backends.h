#pragma once
// Backend factories and shared helpers (internal to transport/).
#include <memory>
#include <string>

#include "transport/participant.h"

namespace fdp::transport::detail {

std::shared_ptr<Participant> make_fastdds_participant(int domain, const ParticipantOptions& o);
std::shared_ptr<Participant> make_cyclonedds_participant(int domain, const ParticipantOptions& o);

// The vendor's profile for these options, read from the profile folder with its placeholders
// replaced (@FDP_PROFILE@ -> profile_name, interface and peer lists). Throws fdp::InputError
// naming the file if it cannot be read.
std::string load_profile(Vendor vendor, const ParticipantOptions& options,
                         const std::string& profile_name);

// Folder the profiles are read from (options.profile_dir, FDP_DDS_PROFILE_DIR, source tree).
std::string profile_dir(const ParticipantOptions& options);

}  // namespace fdp::transport::detail
