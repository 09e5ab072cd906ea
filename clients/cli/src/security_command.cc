#include "wla3/cli/security_command.h"

#include <ctime>
#include <fstream>
#include <ostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "wla3/cli/cli.h"
#include "wla3/dds/security.h"
#include "wla3/idl/control_topics.h"
#include "wla3/idl/robot_topics.h"

namespace wla3::cli {
namespace {

std::string Request(const char* service) { return std::string(service) + "/request"; }
std::string Reply(const char* service) { return std::string(service) + "/reply"; }
std::string Collective() { return std::string(idl::kCollectiveTopicPrefix) + "*"; }

bool HasNumberedPrefix(const std::string& name, const std::string& prefix) {
  if (name.rfind(prefix, 0) != 0 || name.size() == prefix.size()) return false;
  for (size_t i = prefix.size(); i < name.size(); ++i)
    if (name[i] < '0' || name[i] > '9') return false;
  return true;
}

constexpr const char* kDomains =
    "<domains><id_range><min>0</min><max>232</max></id_range></domains>";

std::string TopicList(const std::vector<std::string>& topics) {
  std::string out = "<topics>";
  for (const auto& t : topics) out += "<topic>" + t + "</topic>";
  return out + "</topics>";
}

}  // namespace

Expected<RoleGrant> RoleGrantFor(const std::string& name) {
  using namespace idl;
  if (name == "coordinator")
    return RoleGrant{
        {kAssignmentTopic, kJobStateTopic, Reply(kJobsService), Reply(kEchoService)},
        {kWorkerStatusTopic, kReportTopic, Request(kJobsService), Request(kEchoService)}};
  if (HasNumberedPrefix(name, "worker-"))
    return RoleGrant{{kWorkerStatusTopic, kReportTopic, Request(kEchoService), Collective()},
                     {kAssignmentTopic, Reply(kEchoService), Collective()}};
  if (HasNumberedPrefix(name, "cli-"))
    return RoleGrant{{Request(kJobsService)},
                     {Reply(kJobsService), kJobStateTopic, kWorkerStatusTopic}};
  if (HasNumberedPrefix(name, "policy-"))
    return RoleGrant{{kActionChunkTopic, AnyNamespaceTopic(kActionChunkTopic), kPolicyStatusTopic,
                      kChunkTimingTopic},
                     {kObservationTopic, AnyNamespaceTopic(kObservationTopic), kEpisodeResultTopic,
                      AnyNamespaceTopic(kEpisodeResultTopic)}};
  if (HasNumberedPrefix(name, "robot-"))
    return RoleGrant{{kObservationTopic, AnyNamespaceTopic(kObservationTopic), kEpisodeResultTopic,
                      AnyNamespaceTopic(kEpisodeResultTopic)},
                     {kActionChunkTopic, AnyNamespaceTopic(kActionChunkTopic), kPolicyStatusTopic,
                      kChunkTimingTopic}};
  // The discovery server relays discovery only: it joins the domain with no topic.
  if (name == "discovery") return RoleGrant{};
  return Status::NotFound("identity '" + name +
                          "' has no role (coordinator, discovery, worker-N, cli-N, policy-N, "
                          "robot-N)");
}

std::string GovernanceXml(bool encrypt_collective) {
  auto rule = [](const std::string& expr, const char* metadata, const char* data) {
    return std::string("<topic_rule><topic_expression>") + expr +
           "</topic_expression>"
           "<enable_discovery_protection>true</enable_discovery_protection>"
           "<enable_liveliness_protection>true</enable_liveliness_protection>"
           "<enable_read_access_control>true</enable_read_access_control>"
           "<enable_write_access_control>true</enable_write_access_control>"
           "<metadata_protection_kind>" +
           metadata + "</metadata_protection_kind><data_protection_kind>" + data +
           "</data_protection_kind></topic_rule>\n";
  };
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
       "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
       "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/"
       "omg_shared_ca_governance.xsd\">\n<domain_access_rules><domain_rule>"
    << kDomains
    << "\n<allow_unauthenticated_participants>false</allow_unauthenticated_participants>"
       "<enable_join_access_control>true</enable_join_access_control>"
       "<discovery_protection_kind>ENCRYPT</discovery_protection_kind>"
       "<liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>"
       "<rtps_protection_kind>NONE</rtps_protection_kind>\n<topic_access_rules>\n"
    // Gradients: signed, so that only a worker of the cluster can add into a sum; not
    // encrypted by default (docs/security.md "Costs").
    << (encrypt_collective ? rule(Collective(), "ENCRYPT", "ENCRYPT")
                           : rule(Collective(), "SIGN", "NONE"))
    << rule("*", "ENCRYPT", "ENCRYPT")
    << "</topic_access_rules></domain_rule></domain_access_rules>\n</dds>\n";
  return x.str();
}

Expected<std::string> PermissionsXml(const std::string& name, int64_t not_before_s,
                                     int64_t not_after_s) {
  WLA3_ASSIGN_OR_RETURN(RoleGrant grant, RoleGrantFor(name));
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
       "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
       "xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/"
       "omg_shared_ca_permissions.xsd\">\n<permissions><grant name=\""
    << name << "\">\n<subject_name>" << dds::SubjectFor(name)
    << "</subject_name>\n<validity><not_before>" << dds::PermissionsTime(not_before_s)
    << "</not_before><not_after>" << dds::PermissionsTime(not_after_s)
    << "</not_after></validity>\n";
  if (!grant.publish.empty() || !grant.subscribe.empty()) {
    x << "<allow_rule>" << kDomains;
    if (!grant.publish.empty()) x << "<publish>" << TopicList(grant.publish) << "</publish>";
    if (!grant.subscribe.empty())
      x << "<subscribe>" << TopicList(grant.subscribe) << "</subscribe>";
    x << "</allow_rule>\n";
  }
  x << "<default>DENY</default>\n</grant></permissions>\n</dds>\n";
  return x.str();
}

int SecurityDocuments(const std::string& dir, int days, bool encrypt_collective, std::ostream& out,
                      std::ostream& err) {
  auto write = [&](const std::string& path, const std::string& text) {
    std::ofstream f(path, std::ios::trunc);
    f << text;
    f.close();
    if (!f) err << "wla3 security: cannot write " << path << "\n";
    return static_cast<bool>(f);
  };
  const std::vector<std::string> names = dds::BundleIdentities(dir);
  if (names.empty()) {
    err << "wla3 security: " << dir << "/identities holds no identity\n";
    return kExitRefused;
  }
  // An hour back, for hosts whose clocks run a little behind the one that made them.
  const int64_t now = std::time(nullptr);
  if (!write(dir + "/governance.xml", GovernanceXml(encrypt_collective))) return kExitInternal;
  for (const auto& name : names) {
    Expected<std::string> xml = PermissionsXml(name, now - 3600, now + int64_t(days) * 86400);
    if (!xml.ok()) {
      err << "wla3 security: " << dir << "/identities/" << name << ": " << xml.status().message()
          << "\n";
      return kExitRefused;
    }
    if (!write(dds::BundlePaths{dir}.identity_dir(name) + "/permissions.xml", *xml))
      return kExitInternal;
  }
  out << "wrote governance.xml and " << names.size() << " permissions documents in " << dir << "\n";
  return kExitOk;
}

int SecurityCheck(const std::string& dir, bool json, std::ostream& out, std::ostream& err) {
  const std::vector<dds::BundleProblem> problems = dds::CheckBundle(dir, std::time(nullptr));
  const std::vector<std::string> names = dds::BundleIdentities(dir);
  if (json) {
    nlohmann::json j = {{"dir", dir}, {"identities", names}, {"problems", nlohmann::json::array()}};
    for (const auto& p : problems)
      j["problems"].push_back({{"file", p.file}, {"reason", p.reason}});
    out << j.dump() << "\n";
  } else {
    for (const auto& p : problems) err << p.file << ": " << p.reason << "\n";
    if (problems.empty()) out << dir << ": " << names.size() << " identities, every one valid\n";
  }
  return problems.empty() ? kExitOk : kExitRefused;
}

}  // namespace wla3::cli
