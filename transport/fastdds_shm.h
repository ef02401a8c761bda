#pragma once
// Fast DDS shared-memory hygiene. Only relevant when ParticipantOptions::fastdds_shared_memory is
// on (the shipped profiles are UDP only): a process killed with -9 leaves its segments in
// /dev/shm. This removes those whose lock nobody holds (the rule of `fastdds shm clean`) and
// returns how many files it removed. Called automatically when a shared-memory participant
// starts.
#include <string>

namespace fdp::transport {

int clean_fastdds_shared_memory(const std::string& shm_dir = "/dev/shm");

}  // namespace fdp::transport
