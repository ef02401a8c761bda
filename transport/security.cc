#include "transport/security.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <climits>
#include <cstdlib>

#include "common/error.h"

namespace fdp::transport {

const std::vector<std::string>& security_roles() {
  static const std::vector<std::string> roles = {"router", "actor", "learner",
                                                 "sim",    "ctl",   "launcher"};
  return roles;
}

namespace {

std::string checked_file(const std::string& dir, const std::string& name, const std::string& what) {
  const std::string path = dir + "/" + name;
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) {
    fail("--secure {}: {} {} is missing (deploy/security/make_pki.sh writes it)", dir, what, path);
  }
  if (!S_ISREG(st.st_mode)) fail("--secure {}: {} {} is not a regular file", dir, what, path);
  if (st.st_size == 0) fail("--secure {}: {} {} is empty", dir, what, path);
  if (access(path.c_str(), R_OK) != 0) fail("--secure {}: {} {} is not readable", dir, what, path);
  return path;
}

}  // namespace

SecurityFiles security_files(const std::string& dir, const std::string& role) {
  if (dir.empty()) fail("--secure: the security folder is empty");
  const auto& roles = security_roles();
  if (std::find(roles.begin(), roles.end(), role) == roles.end()) {
    fail("--secure {}: unknown role '{}' (router, actor, learner, sim, ctl or launcher)", dir,
         role);
  }
  char resolved[PATH_MAX];
  if (!realpath(dir.c_str(), resolved)) fail("--secure {}: no such folder", dir);
  const std::string abs = resolved;
  SecurityFiles f;
  f.identity_ca = checked_file(abs, "ca.pem", "identity CA");
  f.certificate = checked_file(abs, role + ".pem", "certificate of role " + role);
  f.private_key = checked_file(abs, role + ".key", "private key of role " + role);
  f.permissions_ca = f.identity_ca;
  f.governance = checked_file(abs, "governance.p7s", "signed governance");
  f.permissions = checked_file(abs, "permissions.p7s", "signed permissions");
  return f;
}

}  // namespace fdp::transport
