#pragma once
// DDS-Security for a graph: the files of one process's identity and of the graph's policy, as
// written by deploy/security/make_pki.sh. Both backends turn them into their vendor's builtin
// plugins (PKI-DH authentication, Access-Permissions, AES-GCM-GMAC).
//
//   ParticipantOptions o;
//   o.security_dir = "/etc/fdp/pki";   // empty: plain DDS
//   o.security_role = "actor";         // names <role>.pem / <role>.key and the permission grant
//
// Secure mode fails closed: a missing or unreadable file, or an unknown role, refuses to create
// the participant with an error naming it; the vendor then refuses identities and documents that
// do not verify against the CA.
#include <string>
#include <vector>

namespace fdp::transport {

// The roles a graph's permissions know, each with its own identity and grant.
const std::vector<std::string>& security_roles();  // router actor learner sim ctl launcher

struct SecurityFiles {
  std::string identity_ca;     // ca.pem
  std::string certificate;     // <role>.pem
  std::string private_key;     // <role>.key
  std::string permissions_ca;  // ca.pem
  std::string governance;      // governance.p7s
  std::string permissions;     // permissions.p7s
};

// Absolute paths of `role`'s files in `dir`, each checked to be a readable, non-empty regular
// file; throws fdp::InputError naming the file (or the role) otherwise.
SecurityFiles security_files(const std::string& dir, const std::string& role);

// Secure graphs live on domains 0..230: the governance document covers them (Cyclone refuses
// a domain range beyond 230).
inline constexpr int kMaxSecureDomain = 230;

}  // namespace fdp::transport
