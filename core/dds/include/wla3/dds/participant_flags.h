// The DDS flags every wla3 process shares: --domain, --profile, --discovery-server,
// --interfaces, --security-dir and --identity, with the environment (WLA3_DOMAIN,
// WLA3_DDS_PROFILE, WLA3_DISCOVERY_SERVER, WLA3_DDS_INTERFACES, WLA3_SECURITY_DIR,
// WLA3_IDENTITY) as their defaults. Read once at the edge
// (main). Header-only, so that only the binaries see CLI11. The control-plane processes
// add their own flags around it (jobs/process_flags.h).
//
//   dds::ParticipantFlags dds_flags;
//   dds_flags.Add(app);
//   CLI11_PARSE(app, argc, argv);
//   Expected<dds::ParticipantOptions> o = dds_flags.Resolve("wla3-policy");
#pragma once

#include <sstream>
#include <string>

#include <CLI/CLI.hpp>

#include "wla3/common/status.h"
#include "wla3/dds/participant.h"

namespace wla3::dds {

struct ParticipantFlags {
  ParticipantOptions participant = ParticipantOptionsFromEnv();
  std::string interfaces;  // comma separated

  void Add(CLI::App& app) {
    interfaces.clear();
    for (size_t i = 0; i < participant.interfaces.size(); ++i)
      interfaces += (i ? "," : "") + participant.interfaces[i];
    app.add_option("--domain", participant.domain,
                   "DDS domain id (env WLA3_DOMAIN, else ROS_DOMAIN_ID)")
        ->capture_default_str();
    app.add_option("--profile", participant.profile,
                   "DDS profile from deploy/dds: local, lan, tcp, secure (env WLA3_DDS_PROFILE)")
        ->capture_default_str();
    app.add_option("--security-dir", participant.security_dir,
                   "secure profile: the bundle from deploy/security/make-pki (env "
                   "WLA3_SECURITY_DIR)");
    app.add_option("--identity", participant.identity,
                   "secure profile: this process's identity in the bundle, e.g. worker-1 (env "
                   "WLA3_IDENTITY)");
    app.add_option("--discovery-server", participant.discovery_server,
                   "IPv4:port of the discovery server, for lan/tcp (env WLA3_DISCOVERY_SERVER)");
    app.add_option("--interfaces", interfaces,
                   "comma-separated IPv4 addresses DDS may use (env WLA3_DDS_INTERFACES)");
  }

  // The validated options, named `name` (the participant name peers see).
  Expected<ParticipantOptions> Resolve(const std::string& name) const {
    ParticipantOptions o = participant;
    o.name = name;
    o.interfaces.clear();
    std::stringstream ss(interfaces);
    std::string item;
    while (std::getline(ss, item, ','))
      if (!item.empty()) o.interfaces.push_back(item);
    WLA3_RETURN_IF_ERROR(o.Validate());
    return o;
  }
};

}  // namespace wla3::dds
