// The robot topics under ROS 2 namespaces (robot_topics.h): which namespaces are valid,
// and the topic names they give.
#include "wla3/idl/robot_topics.h"

#include <gtest/gtest.h>

namespace wla3::idl {
namespace {

TEST(RobotTopics, ValidNamespacesFollowRos2Rules) {
  for (const char* ns : {"", "/", "g1a", "/g1a", "lab/g1a", "/lab/g1_a2", "_x"})
    EXPECT_EQ(NamespaceProblem(ns), "") << ns;
  EXPECT_EQ(NamespaceProblem("g1a/"), "ends with '/'");
  EXPECT_EQ(NamespaceProblem("lab//g1a"), "has an empty token ('//')");
  EXPECT_EQ(NamespaceProblem("//"), "ends with '/'");
  EXPECT_EQ(NamespaceProblem("1lab"), "has a token starting with a digit");
  EXPECT_EQ(NamespaceProblem("lab/2"), "has a token starting with a digit");
  EXPECT_EQ(NamespaceProblem("g1-a"), "has '-' (tokens are letters, digits and '_')");
  EXPECT_EQ(NamespaceProblem(std::string(201, 'a')), "longer than 200 characters");
}

TEST(RobotTopics, ANamespacedTopicGoesBetweenRtAndWla3) {
  EXPECT_EQ(NamespacedTopic("", kObservationTopic), "rt/wla3/observations");
  EXPECT_EQ(NamespacedTopic("/", kActionChunkTopic), "rt/wla3/action_chunks");
  EXPECT_EQ(NamespacedTopic("g1a", kActionChunkTopic), "rt/g1a/wla3/action_chunks");
  EXPECT_EQ(NamespacedTopic("/lab/g1a", kEpisodeResultTopic), "rt/lab/g1a/wla3/episode_results");
  EXPECT_EQ(NamespaceLabel(""), "/");
  EXPECT_EQ(NamespaceLabel("/lab/g1a"), "/lab/g1a");
  EXPECT_EQ(NormalNamespace("/lab"), "lab");
  EXPECT_EQ(AnyNamespaceTopic(kObservationTopic), "rt/*/wla3/observations");
}

TEST(RobotTopics, ANamespacedNameLeadsBackToItsSharedTopic) {
  EXPECT_EQ(BaseOfNamespacedTopic("rt/lab/g1a/wla3/action_chunks"), kActionChunkTopic);
  EXPECT_EQ(BaseOfNamespacedTopic("rt/g1a/wla3/episode_results"), kEpisodeResultTopic);
  EXPECT_EQ(BaseOfNamespacedTopic(NamespacedTopic("g1a", kObservationTopic)), kObservationTopic);
  EXPECT_EQ(BaseOfNamespacedTopic("rt/wla3/observations"), "");       // no namespace
  EXPECT_EQ(BaseOfNamespacedTopic("rt/g1a/wla3/policy_status"), "");  // the service's own
  EXPECT_EQ(BaseOfNamespacedTopic("rt/1a/wla3/observations"), "");    // not a namespace
  EXPECT_EQ(BaseOfNamespacedTopic("xx/g1a/wla3/observations"), "");
}

}  // namespace
}  // namespace wla3::idl
