// DDS Security bundles (core/dds/security.h) on bundles made by deploy/security/make-pki
// with Debian's openssl: what CheckIdentity finds wrong, that Participant::Create refuses
// it naming the file and the reason, and that a secure participant's GUID names its
// identity.
#include "wla3/dds/security.h"

#include <gtest/gtest.h>

#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "test_domain.h"
#include "wla3/dds/participant.h"
#include "wla3/testing/support.h"

namespace wla3::dds {
namespace {

namespace fs = std::filesystem;
using wla3::testing::TempDir;

// make-pki DIR ARGS..., under `faketime` when `fake_time` is set; its output on failure.
std::string MakePki(const std::string& dir, std::vector<std::string> args = {},
                    const std::string& fake_time = "") {
  std::vector<std::string> argv;
  std::string program = wla3::testing::RepoDir() + "/deploy/security/make-pki";
  if (!fake_time.empty()) {
    argv = {fake_time, program};
    program = "/usr/bin/faketime";
  }
  argv.push_back(dir);
  for (auto& a : args) argv.push_back(a);
  auto p = wla3::testing::Command(program, argv);
  p.env["WLA3_BIN_DIR"] = wla3::testing::BinDir();
  auto r = wla3::testing::RunProcess(p, Deadline::InMillis(60000));
  if (!r.ok()) return r.status().ToString();
  return r->exit_code == 0 ? "" : r->output;
}

std::string Problems(const std::vector<BundleProblem>& problems) {
  std::string out;
  for (const auto& p : problems) out += p.file + ": " + p.reason + "\n";
  return out;
}

bool HasProblem(const std::vector<BundleProblem>& problems, const std::string& file,
                const std::string& reason) {
  for (const auto& p : problems)
    if (p.file == file && p.reason.find(reason) != std::string::npos) return true;
  return false;
}

std::string Read(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void Write(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
}

class Bundle : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir("wla3-pki");
    ASSERT_EQ(MakePki(dir_->path()), "");
  }
  static void TearDownTestSuite() { delete dir_; }
  // A copy of the good bundle to break.
  std::string Copy() {
    const std::string to = scratch_.File("bundle");
    fs::copy(dir_->path(), to, fs::copy_options::recursive);
    return to;
  }
  static TempDir* dir_;
  TempDir scratch_{"wla3-pki-copy"};
  const int64_t now_ = std::time(nullptr);
};
TempDir* Bundle::dir_ = nullptr;

TEST_F(Bundle, AFreshBundleHasEveryRoleAndNoProblem) {
  EXPECT_EQ(BundleIdentities(dir_->path()),
            (std::vector<std::string>{"cli-1", "coordinator", "discovery", "policy-1", "robot-1",
                                      "worker-1", "worker-2"}));
  EXPECT_EQ(Problems(CheckBundle(dir_->path(), now_)), "");
}

TEST_F(Bundle, OneChangedByteOfTheGovernanceOrPermissionsBreaksTheSignature) {
  const std::string b = Copy();
  const BundlePaths paths{b};
  for (const std::string& file : {paths.governance(), paths.permissions("worker-1")}) {
    std::string text = Read(file);
    const size_t at = text.find("<default>DENY") != std::string::npos ? text.find("<default>DENY")
                                                                      : text.find("ENCRYPT");
    ASSERT_NE(at, std::string::npos) << file;
    text[at + 1] ^= 0x01;
    Write(file, text);
    EXPECT_TRUE(HasProblem(CheckIdentity(b, "worker-1", now_), file,
                           "signature does not verify against the bundle's ca.pem"))
        << Problems(CheckIdentity(b, "worker-1", now_));
  }
}

TEST_F(Bundle, ACertificateFromAnotherCaIsNamed) {
  const std::string b = Copy();
  TempDir other("wla3-pki-other");
  ASSERT_EQ(MakePki(other.path(), {"--workers", "1"}), "");
  const BundlePaths paths{b};
  for (const char* f : {"cert.pem", "key.pem"})
    fs::copy_file(other.File(std::string("identities/worker-1/") + f),
                  paths.identity_dir("worker-1") + "/" + f, fs::copy_options::overwrite_existing);
  const auto problems = CheckIdentity(b, "worker-1", now_);
  EXPECT_TRUE(
      HasProblem(problems, paths.certificate("worker-1"), "is not signed by the bundle's ca.pem"))
      << Problems(problems);
  // The other identities are untouched.
  EXPECT_EQ(Problems(CheckIdentity(b, "worker-2", now_)), "");
}

TEST_F(Bundle, AnExpiredCertificateSaysWhen) {
  const std::string b = Copy();
  fs::remove_all(BundlePaths{b}.identity_dir("robot-1"));
  // The same CA, an identity made in 2020 for one day.
  ASSERT_EQ(MakePki(b, {"--days", "1"}, "2020-01-01 12:00:00"), "");
  const auto problems = CheckIdentity(b, "robot-1", now_);
  EXPECT_TRUE(
      HasProblem(problems, BundlePaths{b}.certificate("robot-1"), "expired on 2020-01-02 12:00:"))
      << Problems(problems);
}

TEST_F(Bundle, PermissionsForAnotherSubjectAreNamed) {
  const std::string b = Copy();
  const BundlePaths paths{b};
  fs::copy_file(paths.permissions("worker-2"), paths.permissions("worker-1"),
                fs::copy_options::overwrite_existing);
  const auto problems = CheckIdentity(b, "worker-1", now_);
  EXPECT_TRUE(HasProblem(problems, paths.permissions("worker-1"),
                         "grants no permission to the certificate's subject CN=worker-1,O=wla3 "
                         "(it is for CN=worker-2,O=wla3)"))
      << Problems(problems);
}

TEST_F(Bundle, AMissingFileIsNamed) {
  const std::string b = Copy();
  fs::remove(BundlePaths{b}.private_key("cli-1"));
  EXPECT_TRUE(
      HasProblem(CheckIdentity(b, "cli-1", now_), BundlePaths{b}.private_key("cli-1"), "missing"));
  EXPECT_TRUE(HasProblem(CheckIdentity(b, "nobody", now_), BundlePaths{b}.certificate("nobody"),
                         "missing"));
}

TEST_F(Bundle, ParticipantCreateRefusesABadBundleNamingTheFileAndTheReason) {
  const std::string b = Copy();
  std::string text = Read(BundlePaths{b}.governance());
  text[text.find("ENCRYPT") + 2] ^= 0x01;
  Write(BundlePaths{b}.governance(), text);
  ParticipantOptions o;
  o.domain = testing::UniqueDomain();
  o.profile = "secure";
  o.security_dir = b;
  o.identity = "coordinator";
  auto p = Participant::Create(o);
  ASSERT_FALSE(p.ok());
  EXPECT_NE(
      p.status().message().find(BundlePaths{b}.governance() + ": its signature does not verify"),
      std::string::npos)
      << p.status().message();
  o.security_dir.clear();
  EXPECT_FALSE(o.Validate().ok());  // secure without a bundle says what it needs
  EXPECT_NE(o.Validate().message().find("--security-dir"), std::string::npos);
}

TEST_F(Bundle, ASecureParticipantsGuidNamesItsIdentityAndNoOther) {
  ParticipantOptions o;
  o.domain = testing::UniqueDomain();
  o.profile = "secure";
  o.security_dir = dir_->path();
  o.identity = "worker-2";
  auto p = Participant::Create(o);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  const std::string guid = (*p)->guid_prefix();
  EXPECT_TRUE(GuidBelongsTo(guid, "worker-2")) << guid;
  EXPECT_FALSE(GuidBelongsTo(guid, "worker-1")) << guid;
  EXPECT_FALSE(GuidBelongsTo(guid, "coordinator")) << guid;
  EXPECT_FALSE(GuidBelongsTo("zz", "worker-2"));
}

TEST(CommonNameOf, ReadsBothSubjectSpellings) {
  EXPECT_EQ(CommonNameOf("CN=worker-1,O=wla3"), "worker-1");
  EXPECT_EQ(CommonNameOf("/O=wla3/CN=robot-7"), "robot-7");
  EXPECT_EQ(CommonNameOf("O=wla3"), "");
}

}  // namespace
}  // namespace wla3::dds
