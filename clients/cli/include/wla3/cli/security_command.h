// `wla3 security`: the documents of a DDS Security bundle, and its check (docs/security.md).
//
//   wla3 security documents DIR [--days D]   governance.xml and identities/*/permissions.xml
//                                            for the identities in DIR (make-pki signs them)
//   wla3 security check DIR                  every problem, one "FILE: REASON" line each
//
// Roles come from identity names: coordinator, discovery, worker-N, cli-N, policy-N,
// robot-N. RoleGrants says what each role may publish and read; the topics are the
// constants of idl/.../control_topics.h and robot_topics.h, written nowhere else.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::cli {

struct RoleGrant {
  std::vector<std::string> publish;  // topic names or fnmatch patterns
  std::vector<std::string> subscribe;
};

// The grant of the role that identity `name` has; NotFound for a name of no role.
Expected<RoleGrant> RoleGrantFor(const std::string& name);

// The governance document: every domain 0..232 closed to unauthenticated participants;
// discovery and liveliness encrypted; collective topics signed (origin-authenticated),
// or with `encrypt_collective` encrypted too; every other topic's data and metadata
// encrypted. The default is the measured one (docs/security.md "Costs").
std::string GovernanceXml(bool encrypt_collective = false);
// The permissions document for identity `name`, valid from `not_before_s` to
// `not_after_s` (Unix seconds).
Expected<std::string> PermissionsXml(const std::string& name, int64_t not_before_s,
                                     int64_t not_after_s);

// The two commands; the return value is the exit code (cli.h).
int SecurityDocuments(const std::string& dir, int days, bool encrypt_collective, std::ostream& out,
                      std::ostream& err);
int SecurityCheck(const std::string& dir, bool json, std::ostream& out, std::ostream& err);

}  // namespace wla3::cli
