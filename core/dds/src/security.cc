#include "wla3/dds/security.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>
#include <tinyxml2.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <memory>

namespace wla3::dds {
namespace {

namespace fs = std::filesystem;

template <typename T, void (*Free)(T*)>
struct Deleter {
  void operator()(T* p) const { Free(p); }
};
using Bio = std::unique_ptr<BIO, Deleter<BIO, BIO_free_all>>;
using Cert = std::unique_ptr<X509, Deleter<X509, X509_free>>;
using Key = std::unique_ptr<EVP_PKEY, Deleter<EVP_PKEY, EVP_PKEY_free>>;
using Store = std::unique_ptr<X509_STORE, Deleter<X509_STORE, X509_STORE_free>>;
using StoreCtx = std::unique_ptr<X509_STORE_CTX, Deleter<X509_STORE_CTX, X509_STORE_CTX_free>>;
using Pkcs7 = std::unique_ptr<PKCS7, Deleter<PKCS7, PKCS7_free>>;

// The newest OpenSSL error as text, and the queue cleared.
std::string OpenSslError() {
  unsigned long code = 0, last = 0;
  while ((code = ERR_get_error()) != 0) last = code;
  if (last == 0) return "unknown OpenSSL error";
  char buf[256];
  ERR_error_string_n(last, buf, sizeof buf);
  return buf;
}

// The format of permissions' <validity> times.
constexpr const char* kPermissionsTimeFormat = "%Y-%m-%dT%H:%M:%S";

std::string FormatUtc(int64_t t, const char* format) {
  std::time_t tt = static_cast<std::time_t>(t);
  std::tm tm{};
  gmtime_r(&tt, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, format, &tm);
  return buf;
}

std::string UtcText(int64_t t) { return FormatUtc(t, "%Y-%m-%d %H:%M:%S UTC"); }

std::string AsnTimeText(const ASN1_TIME* t) {
  std::tm tm{};
  if (ASN1_TIME_to_tm(t, &tm) != 1) return "an unreadable time";
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return buf;
}

Cert ReadCert(const std::string& path) {
  Bio bio(BIO_new_file(path.c_str(), "r"));
  if (!bio) return nullptr;
  return Cert(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
}

std::string SubjectText(X509_NAME* name) {
  Bio out(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(out.get(), name, 0, XN_FLAG_RFC2253);
  char* data = nullptr;
  const long n = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<size_t>(std::max(0L, n)));
}

// "CN = a , O=b" -> "CN=a,O=b": the spelling Fast DDS compares subject names in.
std::string NormaliseSubject(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (std::isspace(static_cast<unsigned char>(c))) {
      const char prev = out.empty() ? ',' : out.back();
      size_t j = i;
      while (j < s.size() && std::isspace(static_cast<unsigned char>(s[j]))) ++j;
      const char next = j < s.size() ? s[j] : ',';
      if (prev == ',' || prev == '=' || next == ',' || next == '=') continue;
    }
    out += c;
  }
  return out;
}

bool Readable(const std::string& path, std::vector<BundleProblem>* problems) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    problems->push_back({path, "missing (make it with deploy/security/make-pki)"});
    return false;
  }
  Bio bio(BIO_new_file(path.c_str(), "r"));
  if (!bio) {
    problems->push_back({path, "cannot be read: " + OpenSslError()});
    return false;
  }
  return true;
}

// A store that trusts `ca` alone, checking times at now_s.
Store TrustOnly(X509* ca, int64_t now_s) {
  Store store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), ca);
  X509_VERIFY_PARAM* param = X509_STORE_get0_param(store.get());
  X509_VERIFY_PARAM_set_time(param, static_cast<time_t>(now_s));
  return store;
}

// The content of an S/MIME document signed by the CA, or a problem saying why not.
bool VerifiedDocument(const std::string& path, X509* ca, int64_t now_s, std::string* content,
                      std::vector<BundleProblem>* problems) {
  if (!Readable(path, problems)) return false;
  Bio in(BIO_new_file(path.c_str(), "r"));
  BIO* detached = nullptr;
  Pkcs7 p7(SMIME_read_PKCS7(in.get(), &detached));
  Bio detached_owner(detached);
  if (!p7) {
    problems->push_back({path, "is not an S/MIME signed document: " + OpenSslError()});
    return false;
  }
  Store store = TrustOnly(ca, now_s);
  Bio out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), detached, out.get(), PKCS7_TEXT) != 1) {
    problems->push_back(
        {path,
         "its signature does not verify against the bundle's ca.pem (changed since it "
         "was signed, or signed by another CA): " +
             OpenSslError()});
    return false;
  }
  char* data = nullptr;
  const long n = BIO_get_mem_data(out.get(), &data);
  content->assign(data, static_cast<size_t>(std::max(0L, n)));
  return true;
}

// "2027-01-01T00:00:00" (permissions' validity) as Unix seconds, UTC; -1 if malformed.
int64_t ParseXmlTime(const char* text) {
  if (text == nullptr) return -1;
  std::tm tm{};
  const char* end = strptime(text, kPermissionsTimeFormat, &tm);
  if (end == nullptr) return -1;
  return static_cast<int64_t>(timegm(&tm));
}

void CheckPermissions(const std::string& path, const std::string& xml, const std::string& subject,
                      int64_t now_s, std::vector<BundleProblem>* problems) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS) {
    problems->push_back({path, std::string("its signed content is not XML: ") + doc.ErrorStr()});
    return;
  }
  const tinyxml2::XMLElement* perms =
      doc.RootElement() ? doc.RootElement()->FirstChildElement("permissions") : nullptr;
  if (perms == nullptr) {
    problems->push_back({path, "has no <permissions> element"});
    return;
  }
  std::vector<std::string> others;
  for (auto* g = perms->FirstChildElement("grant"); g; g = g->NextSiblingElement("grant")) {
    auto* sn = g->FirstChildElement("subject_name");
    const std::string grant_subject = sn && sn->GetText() ? sn->GetText() : "";
    if (NormaliseSubject(grant_subject) != NormaliseSubject(subject)) {
      others.push_back(grant_subject);
      continue;
    }
    auto* validity = g->FirstChildElement("validity");
    const int64_t from = ParseXmlTime(validity && validity->FirstChildElement("not_before")
                                          ? validity->FirstChildElement("not_before")->GetText()
                                          : nullptr);
    const int64_t to = ParseXmlTime(validity && validity->FirstChildElement("not_after")
                                        ? validity->FirstChildElement("not_after")->GetText()
                                        : nullptr);
    if (from < 0 || to < 0)
      problems->push_back({path, "the grant for " + subject + " has no readable <validity>"});
    else if (now_s < from)
      problems->push_back(
          {path, "the grant for " + subject + " is valid only from " + UtcText(from)});
    else if (now_s > to)
      problems->push_back({path, "the grant for " + subject + " expired on " + UtcText(to)});
    return;
  }
  std::string list;
  for (const auto& o : others) list += (list.empty() ? "" : "; ") + o;
  problems->push_back({path, "grants no permission to the certificate's subject " + subject +
                                 (list.empty() ? "" : " (it is for " + list + ")")});
}

void CheckCa(const BundlePaths& b, Cert* ca, std::vector<BundleProblem>* problems) {
  if (!Readable(b.ca(), problems)) return;
  *ca = ReadCert(b.ca());
  if (!*ca) problems->push_back({b.ca(), "is not a PEM certificate: " + OpenSslError()});
}

void CheckOneIdentity(const BundlePaths& b, X509* ca, const std::string& identity, int64_t now_s,
                      std::vector<BundleProblem>* problems) {
  const std::string cert_path = b.certificate(identity);
  Cert cert;
  if (Readable(cert_path, problems)) {
    cert = ReadCert(cert_path);
    if (!cert) problems->push_back({cert_path, "is not a PEM certificate: " + OpenSslError()});
  }
  std::string subject;
  if (cert) {
    subject = SubjectText(X509_get_subject_name(cert.get()));
    if (NormaliseSubject(subject) != SubjectFor(identity))
      problems->push_back(
          {cert_path, "its subject is " + subject + ", not " + SubjectFor(identity)});
    if (ca != nullptr) {
      Store store = TrustOnly(ca, now_s);
      StoreCtx ctx(X509_STORE_CTX_new());
      X509_STORE_CTX_init(ctx.get(), store.get(), cert.get(), nullptr);
      if (X509_verify_cert(ctx.get()) != 1) {
        const int err = X509_STORE_CTX_get_error(ctx.get());
        std::string why;
        if (err == X509_V_ERR_CERT_HAS_EXPIRED)
          why = "expired on " + AsnTimeText(X509_get0_notAfter(cert.get()));
        else if (err == X509_V_ERR_CERT_NOT_YET_VALID)
          why = "is valid only from " + AsnTimeText(X509_get0_notBefore(cert.get()));
        else if (err == X509_V_ERR_UNABLE_TO_GET_ISSUER_CERT_LOCALLY ||
                 err == X509_V_ERR_CERT_SIGNATURE_FAILURE ||
                 err == X509_V_ERR_UNABLE_TO_GET_ISSUER_CERT)
          why = "is not signed by the bundle's ca.pem (issuer " +
                SubjectText(X509_get_issuer_name(cert.get())) + ")";
        else
          why =
              std::string("does not verify against ca.pem: ") + X509_verify_cert_error_string(err);
        problems->push_back({cert_path, why});
      }
    }
  }
  const std::string key_path = b.private_key(identity);
  if (Readable(key_path, problems)) {
    Bio bio(BIO_new_file(key_path.c_str(), "r"));
    Key key(PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr));
    if (!key)
      problems->push_back({key_path, "is not a PEM private key: " + OpenSslError()});
    else if (cert && X509_check_private_key(cert.get(), key.get()) != 1)
      problems->push_back({key_path, "does not match the public key of " + cert_path});
  }
  if (ca == nullptr) return;
  std::string xml;
  if (VerifiedDocument(b.permissions(identity), ca, now_s, &xml, problems) && cert)
    CheckPermissions(b.permissions(identity), xml, subject, now_s, problems);
}

void CheckGovernance(const BundlePaths& b, X509* ca, int64_t now_s,
                     std::vector<BundleProblem>* problems) {
  std::string xml;
  if (!VerifiedDocument(b.governance(), ca, now_s, &xml, problems)) return;
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS || doc.RootElement() == nullptr ||
      doc.RootElement()->FirstChildElement("domain_access_rules") == nullptr)
    problems->push_back({b.governance(), "its signed content is not a governance document"});
}

}  // namespace

std::string SubjectFor(const std::string& name) { return "CN=" + name + ",O=wla3"; }

std::string PermissionsTime(int64_t unix_s) { return FormatUtc(unix_s, kPermissionsTimeFormat); }

std::vector<BundleProblem> CheckIdentity(const std::string& dir, const std::string& identity,
                                         int64_t now_s) {
  const BundlePaths b{dir};
  std::vector<BundleProblem> problems;
  Cert ca;
  CheckCa(b, &ca, &problems);
  if (ca) CheckGovernance(b, ca.get(), now_s, &problems);
  CheckOneIdentity(b, ca.get(), identity, now_s, &problems);
  return problems;
}

std::vector<std::string> BundleIdentities(const std::string& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir + "/identities", ec))
    if (e.is_directory()) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<BundleProblem> CheckBundle(const std::string& dir, int64_t now_s) {
  const BundlePaths b{dir};
  std::vector<BundleProblem> problems;
  Cert ca;
  CheckCa(b, &ca, &problems);
  if (ca) CheckGovernance(b, ca.get(), now_s, &problems);
  const std::vector<std::string> names = BundleIdentities(dir);
  if (names.empty()) problems.push_back({dir + "/identities", "holds no identity"});
  for (const auto& name : names) CheckOneIdentity(b, ca.get(), name, now_s, &problems);
  return problems;
}

std::vector<std::pair<std::string, std::string>> SecurityProperties(const std::string& dir,
                                                                    const std::string& identity) {
  const BundlePaths b{fs::absolute(dir).lexically_normal().string()};
  const std::string auth = "dds.sec.auth.builtin.PKI-DH.";
  const std::string access = "dds.sec.access.builtin.Access-Permissions.";
  return {
      {"dds.sec.auth.plugin", "builtin.PKI-DH"},
      {auth + "identity_ca", "file://" + b.ca()},
      {auth + "identity_certificate", "file://" + b.certificate(identity)},
      {auth + "private_key", "file://" + b.private_key(identity)},
      {"dds.sec.access.plugin", "builtin.Access-Permissions"},
      {access + "permissions_ca", "file://" + b.ca()},
      {access + "governance", "file://" + b.governance()},
      {access + "permissions", "file://" + b.permissions(identity)},
      {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"},
  };
}

bool GuidBelongsTo(const std::string& guid_text, const std::string& name) {
  std::string guid_hex;  // "01.0f.a2..." (guid_prefix()) or "010fa2..." (SampleMeta)
  for (char c : guid_text)
    if (c != '.') guid_hex += c;
  if (guid_hex.size() < 12) return false;
  // The subject exactly as make-pki's `openssl req -subj /O=wla3/CN=NAME` encodes it.
  std::unique_ptr<X509_NAME, Deleter<X509_NAME, X509_NAME_free>> subject(X509_NAME_new());
  const auto* o = reinterpret_cast<const unsigned char*>("wla3");
  const auto* cn = reinterpret_cast<const unsigned char*>(name.c_str());
  if (X509_NAME_add_entry_by_txt(subject.get(), "O", MBSTRING_UTF8, o, -1, -1, 0) != 1 ||
      X509_NAME_add_entry_by_txt(subject.get(), "CN", MBSTRING_UTF8, cn, -1, -1, 0) != 1)
    return false;
  unsigned char md[32];
  unsigned int length = 0;
  if (X509_NAME_digest(subject.get(), EVP_sha256(), md, &length) != 1 || length != 32) return false;
  uint8_t expected[6];
  expected[0] = 0x80 | (md[0] >> 1);
  for (int i = 1; i < 6; ++i) expected[i] = uint8_t(md[i - 1] << 7) | (md[i] >> 1);
  for (int i = 0; i < 6; ++i) {
    const std::string byte = guid_hex.substr(2 * i, 2);
    if (!std::isxdigit(static_cast<unsigned char>(byte[0])) ||
        !std::isxdigit(static_cast<unsigned char>(byte[1])))
      return false;
    if (std::strtoul(byte.c_str(), nullptr, 16) != expected[i]) return false;
  }
  return true;
}

std::string CommonNameOf(const std::string& subject) {
  // RFC 2253 ("CN=a,O=b") or OpenSSL's one-line form ("/O=b/CN=a").
  const char sep = !subject.empty() && subject[0] == '/' ? '/' : ',';
  size_t start = 0;
  while (start <= subject.size()) {
    size_t end = subject.find(sep, start);
    if (end == std::string::npos) end = subject.size();
    std::string part = NormaliseSubject(subject.substr(start, end - start));
    if (part.size() > 3 && (part.rfind("CN=", 0) == 0 || part.rfind("cn=", 0) == 0))
      return part.substr(3);
    start = end + 1;
  }
  return "";
}

}  // namespace wla3::dds
