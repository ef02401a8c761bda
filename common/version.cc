// Only the programs link this file (fdp_executable): a new commit relinks them, not the tests.
#include "common/program.h"
#include "fdp_version.h"

namespace fdp::program {

std::string version() { return std::string(FDP_VERSION) + " (commit " FDP_GIT_COMMIT ")"; }

}  // namespace fdp::program
