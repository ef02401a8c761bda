#include "common/program.h"

#include <cstdio>

#include "common/error.h"

namespace fdp::program {

namespace {
int report(const std::string& program, const char* message, int code) {
  std::fflush(stdout);
  std::fprintf(stderr, "%s: %s\n", program.c_str(), message);
  return code;
}
}  // namespace

int run(CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  const std::string name =
      app.get_name().empty() && argc > 0 ? std::string(argv[0]) : app.get_name();
  // The program's name, not the path it was started by.
  const std::string program = name.substr(name.find_last_of('/') + 1);
  app.set_version_flag("--version", program + " " + version());
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help, --version
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return report(program, e.what(), kBadInput);
  }
  try {
    return body();
  } catch (const InputError& e) {
    return report(program, e.what(), kBadInput);
  } catch (const std::exception& e) {
    return report(program, e.what(), kRuntimeFailure);
  }
}

}  // namespace fdp::program
