#include "wla3/dds/participant.h"

#include <algorithm>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <mutex>
#include <random>
#include <set>
#include <sstream>

#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/transport/TCPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/attributes/LibrarySettingsAttributes.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "wla3/common/file.h"
#include "wla3/common/log.h"
#include "wla3/dds/security.h"
#include "wla3/dds/shm_janitor.h"

namespace wla3::dds {
namespace fdds = eprosima::fastdds::dds;
namespace frtps = eprosima::fastrtps::rtps;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

std::string EnvOr(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return (v != nullptr && *v != '\0') ? std::string(v) : fallback;
}

std::vector<std::string> SplitCommas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

bool ParseHostPort(const std::string& s, std::string* host, int* port) {
  const auto colon = s.rfind(':');
  if (colon == std::string::npos || colon == 0) return false;
  *host = s.substr(0, colon);
  char* end = nullptr;
  long p = std::strtol(s.c_str() + colon + 1, &end, 10);
  if (end == s.c_str() + colon + 1 || *end != '\0' || p <= 0 || p > 65535) return false;
  *port = static_cast<int>(p);
  frtps::Locator_t probe;
  return frtps::IPLocator::setIPv4(probe, *host);
}

// Fast DDS keeps loaded profiles for the life of the process; load each file once.
Status LoadProfileFile(const std::string& path) {
  static std::mutex mu;
  static std::set<std::string> loaded;
  std::lock_guard<std::mutex> lock(mu);
  if (loaded.count(path) != 0) return Status::Ok();
  if (!std::filesystem::exists(path))
    return Status::NotFound("DDS profile file " + path + " does not exist");
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(path) !=
      ReturnCode_t::RETCODE_OK)
    return Status::InvalidArgument("DDS profile file " + path + " could not be parsed");
  loaded.insert(path);
  return Status::Ok();
}

}  // namespace

namespace {

// The ids that this process's live participants hold (Fast DDS refuses a second one).
std::mutex ids_mu;
std::set<int> ids_in_use;

}  // namespace

// A participant's id sets its ports, its shared-memory port among them. Fast DDS's own
// choice is the lowest id whose ports are free, and kill -9 frees a process's ports: the
// process restarted in its place takes the dead one's id, finds its shared-memory port,
// resets it as a zombie and creates it afresh, while every peer that was writing to the
// dead process keeps writing into the old, unlinked segment (Fast DDS 2.9;
// eProsima/Fast-DDS#4728). A restarted coordinator then hears none of its running workers
// and declares their attempts lost. A random id gives the restarted process other ports;
// where an id's ports are taken, Fast DDS moves on to the next id's (port mutation). The
// ids stay inside the domain's share of the port range and below port 65536.
int DrawParticipantId(int domain) {
  const frtps::PortParameters port;
  const int64_t first_port = int64_t(port.portBase) + int64_t(port.domainIDGain) * domain;
  const int64_t span = std::max<int64_t>(port.offsetd1, port.offsetd3);
  const int64_t gain = std::max<int64_t>(1, port.participantIDGain);
  const int64_t in_domain = (int64_t(port.domainIDGain) - 1 - span) / gain;
  const int64_t below_max = (65535 - first_port - span) / gain;
  const int count = int(std::max<int64_t>(1, std::min(in_domain, below_max) + 1));
  static std::mt19937 draw{std::random_device{}()};
  std::lock_guard<std::mutex> lock(ids_mu);
  const int start = int(draw() % uint32_t(count));
  for (int i = 0; i < count; ++i) {
    const int id = (start + i) % count;
    if (ids_in_use.insert(id).second) return id;
  }
  return -1;
}

void ReleaseParticipantId(int id) {
  if (id < 0) return;
  std::lock_guard<std::mutex> lock(ids_mu);
  ids_in_use.erase(id);
}

Status ParticipantOptions::Validate() const {
  if (domain < 0 || domain > 232)
    return Status::InvalidArgument("ParticipantOptions::domain " + std::to_string(domain) +
                                   " violates 0 <= domain <= 232");
  if (profile != "local" && profile != "lan" && profile != "tcp" && profile != "secure")
    return Status::InvalidArgument("unknown DDS profile '" + profile +
                                   "' (valid: local, lan, tcp, secure)");
  if (profile == "secure" && (security_dir.empty() || identity.empty()))
    return Status::InvalidArgument(
        "DDS profile 'secure' needs a bundle and an identity in it (--security-dir DIR "
        "--identity NAME, or WLA3_SECURITY_DIR and WLA3_IDENTITY; deploy/security/make-pki)");
  if (tcp_listen_port < 0 || tcp_listen_port > 65535)
    return Status::InvalidArgument("ParticipantOptions::tcp_listen_port " +
                                   std::to_string(tcp_listen_port) +
                                   " violates 0 <= tcp_listen_port <= 65535");
  if (participant_lease_ms < 200)
    return Status::InvalidArgument("ParticipantOptions::participant_lease_ms violates >= 200");
  std::string host;
  int port = 0;
  if ((profile == "lan" || profile == "tcp") && discovery_server.empty())
    return Status::InvalidArgument("DDS profile '" + profile +
                                   "' needs a discovery server (--discovery-server IP:PORT or "
                                   "WLA3_DISCOVERY_SERVER)");
  // Fast DDS gained secure discovery servers in 2.10 (eProsima/Fast-DDS#3283); with 2.9
  // (Debian 12) secure participants behind one fail their handshake with "Security
  // manager returns an error" and never match, so say so at start instead.
  if (profile == "secure" && !discovery_server.empty())
    return Status::InvalidArgument(
        "the secure profile cannot use a discovery server (" + discovery_server +
        ") with this Fast DDS (2.9; secure discovery servers need 2.10): run it with simple "
        "discovery (no --discovery-server, no WLA3_DISCOVERY_SERVER) on networks that "
        "carry multicast");
  if (!discovery_server.empty() && !ParseHostPort(discovery_server, &host, &port))
    return Status::InvalidArgument("discovery server '" + discovery_server + "' is not IPv4:port");
  for (const auto& ip : interfaces) {
    frtps::Locator_t probe;
    if (!frtps::IPLocator::setIPv4(probe, ip))
      return Status::InvalidArgument("interface '" + ip + "' is not an IPv4 address");
  }
  return Status::Ok();
}

std::string DefaultProfilesDir() {
  // An installed binary (cmake --install) reads the profiles installed beside it, at the
  // same relative path wherever the prefix was moved; a binary of the build tree finds
  // none there and reads the source tree's.
  if (const std::string exe_dir = ExecutableDir(); !exe_dir.empty()) {
    const std::filesystem::path installed =
        std::filesystem::path(exe_dir) / WLA3_DDS_INSTALLED_RELATIVE_DIR;
    std::error_code ec;
    if (std::filesystem::is_regular_file(installed / "local.xml", ec))
      return installed.lexically_normal().string();
  }
  return WLA3_DDS_PROFILES_DIR;
}

ParticipantOptions ParticipantOptionsFromEnv() {
  ParticipantOptions o;
  // WLA3_DOMAIN, else ROS 2's ROS_DOMAIN_ID (the same DDS domain id), else 0. A value
  // that is not an integer becomes -1, which Validate refuses, rather than domain 0.
  const std::string domain = EnvOr("WLA3_DOMAIN", EnvOr("ROS_DOMAIN_ID", "0"));
  char* end = nullptr;
  const long d = std::strtol(domain.c_str(), &end, 10);
  o.domain = !domain.empty() && *end == '\0' && d >= 0 && d <= 232 ? static_cast<int>(d) : -1;
  if (o.domain < 0)
    WLA3_LOG(kError, "dds") << "the domain '" << domain
                            << "' (WLA3_DOMAIN or ROS_DOMAIN_ID) is not an integer in 0..232";
  o.profile = EnvOr("WLA3_DDS_PROFILE", o.profile);
  o.profiles_dir = EnvOr("WLA3_DDS_DIR", "");
  o.security_dir = EnvOr("WLA3_SECURITY_DIR", "");
  o.identity = EnvOr("WLA3_IDENTITY", "");
  o.discovery_server = EnvOr("WLA3_DISCOVERY_SERVER", "");
  o.interfaces = SplitCommas(EnvOr("WLA3_DDS_INTERFACES", ""));
  o.tcp_listen_port = std::atoi(EnvOr("WLA3_TCP_PORT", "0").c_str());
  return o;
}

// Participants of one process talk through their transports (shared memory, loopback
// UDP), never by Fast DDS's intraprocess shortcut. A worker holds two participants
// (control and the training group's), and in Fast DDS 2.9 the shortcut makes one
// participant's event thread, asserting liveliness, deliver into the other's reader under
// its locks while the training thread deletes that reader: an ABBA deadlock in which the
// reader's destructor waits forever for the event thread (eProsima/Fast-DDS#6193, #3115).
// A worker stuck there stops asserting liveliness, is declared lost, and never comes back.
// The tcp profile keeps the shortcut: there, two participants of one process did not get
// a sample across through their TCP transports within 15 s in 4 of 5 tries
// (DiscoveryServer.TcpProfileParticipantsMatchThroughATcpServer), so the deadlock stays
// possible for a tcp worker. The setting is process-wide, taken from the first
// participant's profile.
void SetIntraprocessDelivery(const std::string& profile) {
  static std::once_flag once;
  std::call_once(once, [&] {
    if (profile == "tcp") return;
    eprosima::fastrtps::LibrarySettingsAttributes settings;
    settings.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
    eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(settings);
  });
}

// Fast DDS's own log is silent unless WLA3_DDS_LOG is error, warning or info.
void ConfigureFastDdsLog() {
  static std::once_flag once;
  std::call_once(once, [] {
    using eprosima::fastdds::dds::Log;
    const std::string level = EnvOr("WLA3_DDS_LOG", "error");
    Log::SetVerbosity(level == "info"      ? Log::Kind::Info
                      : level == "warning" ? Log::Kind::Warning
                                           : Log::Kind::Error);
  });
}

Expected<std::unique_ptr<Participant>> Participant::Create(const ParticipantOptions& options) {
  WLA3_RETURN_IF_ERROR(options.Validate());
  ConfigureFastDdsLog();
  SetIntraprocessDelivery(options.profile);
  // Before this process maps a segment of its own: the RAM that dead ones hold.
  RemoveDeadFastDdsFilesOnce();
  const std::string dir = options.profiles_dir.empty() ? DefaultProfilesDir() : options.profiles_dir;
  WLA3_RETURN_IF_ERROR(LoadProfileFile(dir + "/" + options.profile + ".xml"));

  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile("wla3_" + options.profile, qos) !=
      ReturnCode_t::RETCODE_OK)
    return Status::InvalidArgument("profile 'wla3_" + options.profile + "' missing in " + dir);
  qos.name(options.name);
  if (options.profile == "secure") {
    const std::vector<BundleProblem> problems =
        CheckIdentity(options.security_dir, options.identity, std::time(nullptr));
    if (!problems.empty()) {
      std::string why;
      for (const auto& p : problems) why += (why.empty() ? "" : "; ") + p.file + ": " + p.reason;
      return Status::InvalidArgument("security bundle refused for identity '" + options.identity +
                                     "': " + why);
    }
    for (const auto& [name, value] : SecurityProperties(options.security_dir, options.identity))
      qos.properties().properties().emplace_back(name, value);
  }

  auto& builtin = qos.wire_protocol().builtin;
  builtin.discovery_config.leaseDuration =
      eprosima::fastrtps::Duration_t(static_cast<double>(options.participant_lease_ms) / 1000.0);
  builtin.discovery_config.leaseDuration_announcementperiod =
      eprosima::fastrtps::Duration_t(static_cast<double>(options.participant_lease_ms) / 3000.0);

  const int tcp_port = options.tcp_listen_port;
  // The descriptors belong to the loaded profile and are shared by every participant
  // made from it: change copies, never the originals.
  for (auto& t : qos.transport().user_transports) {
    if (auto udp =
            std::dynamic_pointer_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(t)) {
      auto copy = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(*udp);
      if (!options.interfaces.empty()) copy->interfaceWhiteList = options.interfaces;
      t = copy;
    } else if (auto tcp =
                   std::dynamic_pointer_cast<eprosima::fastdds::rtps::TCPv4TransportDescriptor>(
                       t)) {
      auto copy = std::make_shared<eprosima::fastdds::rtps::TCPv4TransportDescriptor>(*tcp);
      if (!options.interfaces.empty()) copy->interfaceWhiteList = options.interfaces;
      copy->listening_ports.clear();
      if (tcp_port > 0) copy->add_listener_port(static_cast<uint16_t>(tcp_port));
      t = copy;
    }
  }

  if (!options.discovery_server.empty()) {
    std::string host;
    int port = 0;
    ParseHostPort(options.discovery_server, &host, &port);
    eprosima::fastdds::rtps::RemoteServerAttributes server;
    // `fastdds discovery -i 0` uses the well-known prefix for server id 0.
    eprosima::fastdds::rtps::get_server_client_default_guidPrefix(0, server.guidPrefix);
    frtps::Locator_t locator;
    locator.kind = options.profile == "tcp" ? LOCATOR_KIND_TCPv4 : LOCATOR_KIND_UDPv4;
    frtps::IPLocator::setIPv4(locator, host);
    if (options.profile == "tcp") {
      frtps::IPLocator::setPhysicalPort(locator, static_cast<uint16_t>(port));
      frtps::IPLocator::setLogicalPort(locator, static_cast<uint16_t>(port));
    } else {
      locator.port = static_cast<uint32_t>(port);
    }
    server.metatrafficUnicastLocatorList.push_back(locator);
    builtin.discovery_config.discoveryProtocol = frtps::DiscoveryProtocol_t::CLIENT;
    builtin.discovery_config.m_DiscoveryServers.push_back(server);
  }

  std::unique_ptr<Participant> p(new Participant(options));
  p->participant_id_ = DrawParticipantId(options.domain);
  qos.wire_protocol().participant_id = p->participant_id_;
  p->participant_ = factory->create_participant(options.domain, qos);
  if (p->participant_ == nullptr)
    return Status::Unavailable("Fast DDS could not create a participant on domain " +
                               std::to_string(options.domain) + " with profile '" +
                               options.profile + "'");
  p->publisher_ = p->participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  p->subscriber_ = p->participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (p->publisher_ == nullptr || p->subscriber_ == nullptr)
    return Status::Unavailable("Fast DDS could not create a publisher or subscriber");
  WLA3_LOG(kDebug, "dds") << "participant '" << options.name << "' on domain " << options.domain
                          << " profile " << options.profile << " guid " << p->guid_prefix();
  return p;
}

Participant::~Participant() {
  if (participant_ != nullptr) {
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  ReleaseParticipantId(participant_id_);
}

std::string Participant::guid_prefix() const {
  std::ostringstream out;
  out << participant_->guid().guidPrefix;
  return out.str();
}

Expected<fdds::Topic*> Participant::GetTopic(const std::string& topic_name,
                                             fdds::TopicDataType* type) {
  fdds::TypeSupport support(type);  // owns `type` from here on
  std::lock_guard<std::mutex> lock(topics_mu_);
  // One registration per type and participant: its size is the sample bound of every
  // topic of the type here (TopicQos::max_sample_bytes), so another bound is refused.
  if (fdds::TypeSupport registered = participant_->find_type(support.get_type_name());
      !registered.empty() && registered->m_typeSize != support->m_typeSize)
    return Status::InvalidArgument(
        "topic '" + topic_name + "': type " + support.get_type_name() +
        " is already registered in this participant with a sample size of " +
        std::to_string(registered->m_typeSize) + " bytes, not " +
        std::to_string(support->m_typeSize) + " (one max_sample_bytes per type)");
  auto it = topics_.find(topic_name);
  if (it != topics_.end()) {
    if (it->second->get_type_name() != support.get_type_name())
      return Status::InvalidArgument("topic '" + topic_name + "' already has type " +
                                     it->second->get_type_name());
    return it->second;
  }
  if (participant_->find_type(support.get_type_name()).empty()) {
    if (support.register_type(participant_) != ReturnCode_t::RETCODE_OK)
      return Status::Unavailable("cannot register DDS type " + support.get_type_name());
  }
  fdds::Topic* topic =
      participant_->create_topic(topic_name, support.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) return Status::Unavailable("cannot create DDS topic '" + topic_name + "'");
  topics_[topic_name] = topic;
  return topic;
}

}  // namespace wla3::dds
