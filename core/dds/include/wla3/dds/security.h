// DDS Security bundles: the files of the `secure` profile (docs/security.md), their
// checks, and the Fast DDS properties that load them.
//
// A bundle is a folder made by deploy/security/make-pki:
//   ca.pem                      the CA: it signs identities and documents alike
//   governance.p7s              the domain governance, signed (S/MIME) by the CA
//   identities/NAME/cert.pem    NAME's certificate, subject "CN=NAME,O=wla3"
//   identities/NAME/key.pem     its private key
//   identities/NAME/permissions.p7s   what NAME may publish and read, signed by the CA
// A host needs ca.pem, governance.p7s and its own identities/NAME only.
//
//   for (const BundleProblem& p : CheckIdentity(dir, "worker-1", std::time(nullptr)))
//     std::cerr << p.file << ": " << p.reason << "\n";
//
// Fast DDS's own refusal of a bad bundle names neither the file nor the reason, so
// Participant::Create runs CheckIdentity first (participant.h).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::dds {

struct BundlePaths {
  std::string dir;
  std::string ca() const { return dir + "/ca.pem"; }
  std::string governance() const { return dir + "/governance.p7s"; }
  std::string identity_dir(const std::string& identity) const {
    return dir + "/identities/" + identity;
  }
  std::string certificate(const std::string& identity) const {
    return identity_dir(identity) + "/cert.pem";
  }
  std::string private_key(const std::string& identity) const {
    return identity_dir(identity) + "/key.pem";
  }
  std::string permissions(const std::string& identity) const {
    return identity_dir(identity) + "/permissions.p7s";
  }
};

// The subject make-pki gives identity `name`, in RFC 2253 order, as permissions name it.
std::string SubjectFor(const std::string& name);

// A time as permissions' <validity> writes it ("2027-01-01T00:00:00", UTC), the form
// CheckIdentity reads.
std::string PermissionsTime(int64_t unix_s);

struct BundleProblem {
  std::string file;    // the file at fault
  std::string reason;  // what is wrong with it, e.g. "expired on 2026-01-01 00:00:00 UTC"
};

// What is wrong with `identity` in the bundle at `dir` at time `now_s` (Unix seconds):
// missing or unreadable files; a certificate not signed by ca.pem, expired or not yet
// valid, or whose subject is not SubjectFor(identity); a key that does not match it;
// governance or permissions whose S/MIME signature does not verify against ca.pem (a
// changed byte, another CA); permissions for another subject or outside their validity.
// Empty when the identity can join a secure domain.
std::vector<BundleProblem> CheckIdentity(const std::string& dir, const std::string& identity,
                                         int64_t now_s);
// The names under dir/identities, sorted.
std::vector<std::string> BundleIdentities(const std::string& dir);
// CheckIdentity for every identity of the bundle (the CA and governance checked once).
std::vector<BundleProblem> CheckBundle(const std::string& dir, int64_t now_s);

// The participant properties that make Fast DDS's built-in plugins (PKI-DH,
// Access-Permissions, AES-GCM-GMAC) use `identity` of the bundle at `dir`.
std::vector<std::pair<std::string, std::string>> SecurityProperties(const std::string& dir,
                                                                    const std::string& identity);

// Whether a participant's GUID (hex, as SampleMeta::writer_guid or
// Participant::guid_prefix() give it) belongs to identity `name`. Under PKI-DH a participant's GUID
// prefix begins with 47 bits of the SHA-256 of its certificate's subject, and the handshake checks
// them against the certificate it proves it holds; so the GUID names the authenticated identity.
// This is how a receiver checks what DDS access control cannot: that a worker reports only as
// itself.
bool GuidBelongsTo(const std::string& guid_hex, const std::string& name);

// The common name of a remote participant's authenticated certificate, from the
// identity token of its discovery data (property "dds.cert.sn" of PKI-DH), e.g.
// "worker-1" from "CN=worker-1,O=wla3" or "/O=wla3/CN=worker-1". Empty if none.
std::string CommonNameOf(const std::string& subject);

}  // namespace wla3::dds
