// The flags of the control-plane processes (coordinator, worker, CLI): the DDS flags every
// wla3 process shares (dds/participant_flags.h) and --lease-ms, --log-level, --version,
// read once at the edge (main) into DdsTransportOptions. Header-only so that only the binaries see
// CLI11.
//
//   CLI::App app{"wla3-worker"};
//   ProcessFlags flags;
//   flags.Add(app, "wla3-worker");
//   CLI11_PARSE(app, argc, argv);
//   Expected<DdsTransportOptions> dds = flags.Resolve();
#pragma once

#include <cstdlib>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "wla3/common/build_info.h"
#include "wla3/common/log.h"
#include "wla3/dds/participant_flags.h"
#include "wla3/jobs/dds_transport.h"

namespace wla3::jobs {

struct ProcessFlags {
  dds::ParticipantFlags dds;  // --domain, --profile, --discovery-server, --interfaces
  int64_t lease_ms = 3000;
  std::string log_level = "info";

  void Add(CLI::App& app, const std::string& program) {
    if (const char* e = std::getenv("WLA3_LEASE_MS")) lease_ms = std::atoll(e);
    dds.Add(app);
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
    WLA3_ASSIGN_OR_RETURN(o.participant, dds.Resolve(dds.participant.name));
    o.liveliness_lease_ms = lease_ms;
    WLA3_RETURN_IF_ERROR(o.Validate());
    return o;
  }
};

}  // namespace wla3::jobs
