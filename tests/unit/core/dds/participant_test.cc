#include "wla3/dds/participant.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace wla3::dds
