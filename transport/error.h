#pragma once
// Middleware failures surface as TransportError (an fdp::Error) carrying the vendor, the
// operation, its context (topic, type, domain) and the vendor's return code. Each backend
// turns return codes into this exception at one place (its check() helper).
#include <string>

#include "common/error.h"

namespace fdp::transport {

class TransportError : public fdp::Error {
 public:
  using fdp::Error::Error;
};

// The single choke point: throws TransportError("<vendor> <operation> failed (<code>): <context>").
[[noreturn]] void throw_middleware_error(const char* vendor, const std::string& operation,
                                         const std::string& context, int code,
                                         const std::string& code_name);

}  // namespace fdp::transport
