#include "common/error.h"

namespace fdp {

void assert_failed(const char* expr, const char* file, int line, const std::string& msg) {
  throw std::logic_error(fmt::format("internal error at {}:{}: {} ({})", file, line, expr, msg));
}

}  // namespace fdp
