// The collective transport of one rank of a stage attempt, chosen from the process's DDS
// settings: shared-memory rings with DDS presence when every rank is on this host (the
// "local" profile, or no DDS settings at all), DDS streams between hosts otherwise
// (with the secure profile's identity when it is "secure").
//
// A worker hands stages a TransportFactory made from its own settings
// (TransportFactoryFor), so that no stage reads DDS settings or opens a participant
// itself; an in-process test does the same with the settings of its private domain.
//
//   collective::TransportFactory open = collective::TransportFactoryFor(&participant_options);
//   WLA3_ASSIGN_OR_RETURN(auto transport, open("job-3.s1.a0", /*rank=*/1, /*lease_ms=*/1500));
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "wla3/collective/transport.h"
#include "wla3/common/status.h"

namespace wla3::dds {
struct ParticipantOptions;
}  // namespace wla3::dds

namespace wla3::collective {

// Opens the transport of `rank` in the attempt `attempt_id` (every rank of one attempt
// passes the same id: it names the job key of the streams), declaring a peer lost after
// `lease_ms` without a heartbeat.
using TransportFactory = std::function<Expected<std::unique_ptr<Transport>>(
    const std::string& attempt_id, int rank, int64_t lease_ms)>;

// Opens one as described above. `dds` may be null: shared memory on this host, on the
// default domain. The settings are read at each call, so `*dds` must outlive the calls.
Expected<std::unique_ptr<Transport>> CreateAttemptTransport(const dds::ParticipantOptions* dds,
                                                            const std::string& attempt_id, int rank,
                                                            int64_t lease_ms);

// A factory over CreateAttemptTransport with these settings (kept by pointer).
TransportFactory TransportFactoryFor(const dds::ParticipantOptions* dds);

}  // namespace wla3::collective
