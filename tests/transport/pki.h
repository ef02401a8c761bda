#pragma once
// A DDS-Security PKI for tests and benchmarks, made by the script users run.
#include <string>

namespace fdp::testing {

// Runs deploy/security/make_pki.sh DIR (DIR must not hold a PKI yet); false if it failed.
bool make_pki(const std::string& dir);

}  // namespace fdp::testing
