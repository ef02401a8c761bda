// GoogleTest main for every fdp test: thread count fixed (never implicit), fdp loggers quiet
// unless FDP_LOG_LEVEL says otherwise.
#include <gtest/gtest.h>

#include <cstdlib>

#include "common/log.h"
#include "common/runtime_env.h"

int main(int argc, char** argv) {
  fdp::runtime::prepare_process(argv, {});
  if (!std::getenv("FDP_LOG_LEVEL")) fdp::log::set_level(spdlog::level::warn);
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
