// The flags every wla3 process shares (--domain, --profile, --discovery-server,
// --interfaces, --lease-ms, --log-level, --version), read once at the edge (main) into
// DdsTransportOptions. Header-only so that only the binaries see CLI11.
//
//   CLI::App app{"wla3-worker"};
//   ProcessFlags flags;
//   flags.Add(app, "wla3-worker");
//   CLI11_PARSE(app, argc, argv);
//   Expected<DdsTransportOptions> dds = flags.Resolve();
#pragma once

#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>

#include "wla3/common/build_info.h"
#include "wla3/common/log.h"
#include "wla3/jobs/dds_transport.h"

namespace wla3::jobs {

struct ProcessFlags {
  dds::ParticipantOptions participant = dds::ParticipantOptionsFromEnv();
  std::string interfaces;  // comma separated
  int64_t lease_ms = 3000;
  std::string log_level = "info";

  void Add(CLI::App& app, const std::string& program) {
    if (const char* e = std::getenv("WLA3_LEASE_MS")) lease_ms = std::atoll(e);
    for (size_t i = 0; i < participant.interfaces.size(); ++i)
      interfaces += (i ? "," : "") + participant.interfaces[i];
    app.add_option("--domain", participant.domain, "DDS domain id (env WLA3_DOMAIN)")
        ->capture_default_str();
    app.add_option("--profile", participant.profile,
                   "DDS profile from deploy/dds: local, lan, tcp (env WLA3_DDS_PROFILE)")
        ->capture_default_str();
    app.add_option("--discovery-server", participant.discovery_server,
                   "IPv4:port of the discovery server, for lan/tcp (env WLA3_DISCOVERY_SERVER)");
    app.add_option("--interfaces", interfaces,
                   "comma-separated IPv4 addresses DDS may use (env WLA3_DDS_INTERFACES)");
    app.add_option("--lease-ms", lease_ms,
                   "worker liveliness lease in ms; the same on every process (env WLA3_LEASE_MS)")
        ->capture_default_str();
    app.add_option("--log-level", log_level, "debug, info, warning, error, off")
        ->capture_default_str();
    app.set_version_flag("--version", VersionString(program.c_str()));
  }

  // Applies --log-level and returns the validated transport options.
  Expected<DdsTransportOptions> Resolve() {
    auto level = ParseLogLevel(log_level);
    if (!level.ok()) return level.status();
    SetLogLevel(*level);
    DdsTransportOptions o;
    o.participant = participant;
    o.participant.interfaces.clear();
    std::stringstream ss(interfaces);
    std::string item;
    while (std::getline(ss, item, ','))
      if (!item.empty()) o.participant.interfaces.push_back(item);
    o.liveliness_lease_ms = lease_ms;
    WLA3_RETURN_IF_ERROR(o.Validate());
    return o;
  }
};

}  // namespace wla3::jobs
