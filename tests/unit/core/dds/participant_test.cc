#include "wla3/dds/participant.h"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>

#include <cstdlib>
#include <memory>
#include <set>
#include <vector>

#include "test_domain.h"

namespace wla3::dds {
namespace {

TEST(ParticipantOptions, RejectsOutOfRangeDomainAndUnknownProfile) {
  ParticipantOptions o;
  o.domain = 233;
  EXPECT_NE(o.Validate().message().find("0 <= domain <= 232"), std::string::npos);
  o.domain = 1;
  o.profile = "wifi";
  EXPECT_NE(o.Validate().message().find("valid: local, lan, tcp"), std::string::npos);
}

TEST(ParticipantOptions, LanNeedsAWellFormedDiscoveryServer) {
  ParticipantOptions o;
  o.profile = "lan";
  EXPECT_NE(o.Validate().message().find("needs a discovery server"), std::string::npos);
  o.discovery_server = "127.0.0.1";
  EXPECT_NE(o.Validate().message().find("is not IPv4:port"), std::string::npos);
  o.discovery_server = "127.0.0.1:11811";
  EXPECT_TRUE(o.Validate().ok());
  o.interfaces = {"not-an-ip"};
  EXPECT_NE(o.Validate().message().find("interface 'not-an-ip'"), std::string::npos);
}

// Fast DDS 2.9 cannot put secure participants behind a discovery server: refused with
// the reason before any participant is made.
TEST(ParticipantOptions, SecureRefusesADiscoveryServer) {
  ParticipantOptions o;
  o.profile = "secure";
  o.security_dir = "/etc/wla3/pki";  // Validate checks options only, not the files
  o.identity = "worker-1";
  o.discovery_server = "127.0.0.1:11811";
  const Status s = o.Validate();
  EXPECT_EQ(s.code(), Code::kInvalidArgument);
  EXPECT_NE(s.message().find("secure discovery servers need 2.10"), std::string::npos)
      << s.message();
  o.discovery_server.clear();
  EXPECT_EQ(o.Validate().message().find("discovery server"), std::string::npos);
}

TEST(Participant, MissingProfileFileIsNotFound) {
  ParticipantOptions o;
  o.domain = testing::UniqueDomain();
  o.profiles_dir = "/nonexistent/dds";
  auto p = Participant::Create(o);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), Code::kNotFound);
  EXPECT_NE(p.status().message().find("/nonexistent/dds/local.xml"), std::string::npos);
}

TEST(Participant, LocalProfileCreatesAParticipant) {
  ParticipantOptions o;
  o.domain = testing::UniqueDomain();
  o.name = "participant_test";
  auto p = Participant::Create(o);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ((*p)->guid_prefix().size(), 35u);  // 12 bytes as "xx.xx.…"
}

// The participant id is the 9th byte of the GUID prefix (Fast DDS puts it in bytes 8..11).
int IdOf(const Participant& p) { return p.raw()->guid().guidPrefix.value[8]; }

// Fast DDS alone gives a process's first participant the lowest id whose ports are free,
// so a process that replaces a killed one takes its id and its shared-memory port, and
// peers still writing into the dead one's segment go unheard. Ids are drawn instead. Each
// replacement is a fresh process (gtest's threadsafe death-test style re-executes this
// binary) that dies without closing its participant, as kill -9 leaves it, and reports
// its id as its exit code. All five equal by chance: about 1 in 10^8.
TEST(ParticipantDeathTest, AProcessInAKilledOnesPlaceTakesADrawnId) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  ParticipantOptions o;
  o.domain = testing::UniqueDomain();
  std::set<int> ids;
  for (int i = 0; i < 5; ++i) {
    EXPECT_EXIT(
        {
          auto p = Participant::Create(o);
          std::_Exit(p.ok() ? IdOf(**p) : 255);
        },
        [&](int status) {
          ids.insert(WEXITSTATUS(status));
          return WIFEXITED(status) && WEXITSTATUS(status) != 255;
        },
        "");
  }
  EXPECT_GE(ids.size(), 2u);
}

TEST(Participant, LiveParticipantsOfOneProcessHoldDistinctIds) {
  ParticipantOptions o;
  o.domain = testing::UniqueDomain();
  std::vector<std::unique_ptr<Participant>> live;
  std::set<int> ids;
  for (int i = 0; i < 4; ++i) {
    auto p = Participant::Create(o);
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    ids.insert(IdOf(**p));
    live.push_back(std::move(*p));
  }
  EXPECT_EQ(ids.size(), 4u);
}

// Ids keep every port of the participant inside its domain's share of the port range and
// below 65536 (Fast DDS's default parameters: 7400 + 250 * domain + 11 + 2 * id), and an
// id stays held until it is released.
TEST(DrawParticipantId, IdsFitTheDomainsPortsAndAreHeldUntilReleased) {
  std::set<int> held;
  for (int domain : {0, 100, 232}) {
    for (int i = 0; i < 50; ++i) {
      const int id = DrawParticipantId(domain);
      ASSERT_GE(id, 0);
      EXPECT_LE(11 + 2 * id, 249) << "id " << id << " leaves domain " << domain << "'s ports";
      EXPECT_LE(7400 + 250 * domain + 11 + 2 * id, 65535) << "id " << id << ", domain " << domain;
      EXPECT_TRUE(held.insert(id).second) << "id " << id << " handed out twice";
      if (domain == 232 && held.size() >= 60) break;  // domain 232 has 63 ids
    }
    for (int id : held) ReleaseParticipantId(id);
    held.clear();
  }
}

TEST(ParticipantOptionsFromEnv, ReadsTheWla3Variables) {
  setenv("WLA3_DOMAIN", "17", 1);
  setenv("WLA3_DDS_PROFILE", "lan", 1);
  setenv("WLA3_DISCOVERY_SERVER", "10.0.0.1:11811", 1);
  setenv("WLA3_DDS_INTERFACES", "10.0.0.2,127.0.0.1", 1);
  ParticipantOptions o = ParticipantOptionsFromEnv();
  EXPECT_EQ(o.domain, 17);
  EXPECT_EQ(o.profile, "lan");
  EXPECT_EQ(o.discovery_server, "10.0.0.1:11811");
  EXPECT_EQ(o.interfaces, (std::vector<std::string>{"10.0.0.2", "127.0.0.1"}));
  for (const char* v :
       {"WLA3_DOMAIN", "WLA3_DDS_PROFILE", "WLA3_DISCOVERY_SERVER", "WLA3_DDS_INTERFACES"})
    unsetenv(v);
}

TEST(ParticipantOptionsFromEnv, RosDomainIdSetsTheDomainUnlessWla3DomainDoes) {
  setenv("ROS_DOMAIN_ID", "42", 1);
  EXPECT_EQ(ParticipantOptionsFromEnv().domain, 42);
  setenv("WLA3_DOMAIN", "17", 1);
  EXPECT_EQ(ParticipantOptionsFromEnv().domain, 17);
  unsetenv("WLA3_DOMAIN");
  unsetenv("ROS_DOMAIN_ID");
  EXPECT_EQ(ParticipantOptionsFromEnv().domain, 0);
  // Not a domain id: refused by Validate, never domain 0 in silence.
  for (const char* bad : {"x", "3x", "-1", "233"}) {
    setenv("ROS_DOMAIN_ID", bad, 1);
    ParticipantOptions o = ParticipantOptionsFromEnv();
    EXPECT_EQ(o.domain, -1) << bad;
    EXPECT_FALSE(o.Validate().ok()) << bad;
  }
  unsetenv("ROS_DOMAIN_ID");
}

}  // namespace
}  // namespace wla3::dds
