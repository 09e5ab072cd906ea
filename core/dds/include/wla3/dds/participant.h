// DDS participants for every wla3 process.
//
// A Participant is created from a named XML profile in deploy/dds/ (local, lan, tcp),
// then adjusted for what only the command line knows: the domain, the discovery server
// address (lan, tcp) and the network-interface whitelist. Everything a topic needs
// intrinsically (reliability, durability, history) is set in code by TopicQos
// (topic_qos.h); transports and discovery live in the XML.
//
//   ParticipantOptions opts = ParticipantOptionsFromEnv();   // WLA3_DOMAIN, ...
//   opts.name = "wla3-coordinator";
//   WLA3_ASSIGN_OR_RETURN(auto participant, Participant::Create(opts));
//
// Thread-safety: a Participant may be used from any thread; Fast DDS serialises
// entity creation internally. It must outlive every Writer/Reader made from it.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "wla3/common/status.h"

namespace eprosima::fastdds::dds {
class DomainParticipant;
class Topic;
class Publisher;
class Subscriber;
class TopicDataType;
}  // namespace eprosima::fastdds::dds

namespace wla3::dds {

struct ParticipantOptions {
  // DDS domain id. Default: 0, or env WLA3_DOMAIN, else env ROS_DOMAIN_ID (a ROS 2
  // workspace's domain). REQUIRES: 0 <= domain <= 232.
  int domain = 0;
  // Profile file deploy/dds/<profile>.xml: "local" (shared memory + UDP loopback, one
  // host), "lan" (UDP with a discovery server, several hosts), "tcp" (TCPv4 with a
  // discovery server, for networks without multicast or UDP), "secure" (DDS Security:
  // authenticated, access-controlled and encrypted; lan's transports; needs
  // security_dir and identity). Default: "local", or env WLA3_DDS_PROFILE.
  std::string profile = "local";
  // secure profile: the bundle folder made by deploy/security/make-pki (security.h) and
  // the identity in it this participant authenticates as ("worker-1"). Default: env
  // WLA3_SECURITY_DIR, WLA3_IDENTITY.
  std::string security_dir;
  std::string identity;
  // Participant name shown to DDS tools. Default: "wla3".
  std::string name = "wla3";
  // Folder with the profile XML files. Default: env WLA3_DDS_DIR, else
  // DefaultProfilesDir().
  std::string profiles_dir;
  // "IPv4:port" of the discovery server. REQUIRED for lan and tcp. Default: env
  // WLA3_DISCOVERY_SERVER.
  std::string discovery_server;
  // IPv4 addresses the participant may use (UDP/TCP). Empty: the profile's choice.
  // Default: env WLA3_DDS_INTERFACES (comma separated).
  std::vector<std::string> interfaces;
  // tcp profile: the port this participant accepts TCP connections on, so that peers
  // can reach it. 0: connect out only (then it can talk only to listening peers).
  // Default: env WLA3_TCP_PORT, else 0. REQUIRES: 0 <= tcp_listen_port <= 65535.
  int tcp_listen_port = 0;
  // Participant liveliness lease: how long peers wait before dropping this
  // participant after it dies. Unit: ms. Default: 3000. REQUIRES: >= 200.
  int64_t participant_lease_ms = 3000;

  // OK, or InvalidArgument naming the first option that breaks its rule.
  Status Validate() const;
};

// Defaults overridden by the WLA3_* environment variables named above.
ParticipantOptions ParticipantOptionsFromEnv();

// The profiles an installed binary was installed with (<prefix>/share/wla3/dds, found
// relative to the running executable, so a moved prefix still finds them), else the
// source tree's deploy/dds as configured at build time.
std::string DefaultProfilesDir();

// A participant id for `domain`, drawn at random among the ids whose ports (Fast DDS's
// default port parameters) fit the domain's share of the port range, and held for this
// process until ReleaseParticipantId. Participant::Create uses it, and so must any code
// that creates a Fast DDS participant itself: Fast DDS's own choice, the lowest id whose
// ports are free, makes a process restarted after kill -9 take the dead one's
// shared-memory port and go unheard (participant.cc). -1 when every id is held.
int DrawParticipantId(int domain);
void ReleaseParticipantId(int id);

class Participant {
 public:
  // Loads the profile, applies the options and creates the participant, one publisher
  // and one subscriber. Errors: InvalidArgument (options; a secure bundle that fails
  // CheckIdentity, naming each file and reason), NotFound (profile file), Unavailable
  // (Fast DDS refused to create an entity).
  static Expected<std::unique_ptr<Participant>> Create(const ParticipantOptions& options);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  const ParticipantOptions& options() const { return options_; }
  // "01.0f.xx...": this participant's GUID prefix, to tell processes apart in logs.
  std::string guid_prefix() const;

  // Registers `type` (taking ownership; ignored if the name is registered already) and
  // returns the topic `topic_name`, created once per name.
  Expected<eprosima::fastdds::dds::Topic*> GetTopic(const std::string& topic_name,
                                                    eprosima::fastdds::dds::TopicDataType* type);

  eprosima::fastdds::dds::DomainParticipant* raw() const { return participant_; }
  eprosima::fastdds::dds::Publisher* publisher() const { return publisher_; }
  eprosima::fastdds::dds::Subscriber* subscriber() const { return subscriber_; }

 private:
  explicit Participant(ParticipantOptions options) : options_(std::move(options)) {}

  ParticipantOptions options_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  int participant_id_ = -1;  // from DrawParticipantId; -1 lets Fast DDS choose
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::mutex topics_mu_;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
};

}  // namespace wla3::dds
