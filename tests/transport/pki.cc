#include "tests/transport/pki.h"

#include <cstdlib>

#ifndef FDP_SOURCE_DIR
#error "FDP_SOURCE_DIR must name the source tree"
#endif

namespace fdp::testing {

bool make_pki(const std::string& dir) {
  const std::string cmd =
      std::string(FDP_SOURCE_DIR) + "/deploy/security/make_pki.sh '" + dir + "' > /dev/null";
  return std::system(cmd.c_str()) == 0;
}

}  // namespace fdp::testing
