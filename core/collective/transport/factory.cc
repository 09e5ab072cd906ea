#include "wla3/collective/transport/factory.h"

#include "wla3/collective/transport/dds.h"
#include "wla3/collective/transport/shm.h"
#include "wla3/common/hash.h"
#include "wla3/dds/participant.h"

namespace wla3::collective {

Expected<std::unique_ptr<Transport>> CreateAttemptTransport(const dds::ParticipantOptions* dds,
                                                            const std::string& attempt_id, int rank,
                                                            int64_t lease_ms) {
  DdsTransportOptions dto;
  dto.job = Hash64(attempt_id);
  dto.member = static_cast<uint16_t>(rank);
  dto.lease_ms = lease_ms;
  const bool network = dds != nullptr && dds->profile != "local";
  if (dds != nullptr) {
    dto.domain = dds->domain;
    dto.interfaces = dds->interfaces;
    if (dds->profile == "secure") {
      dto.security_dir = dds->security_dir;
      dto.identity = dds->identity;
    }
  }
  if (network) {
    dto.mode = DdsMode::kNetwork;
    return CreateDdsTransport(dto);
  }
  ShmTransportOptions so;
  so.dds = dto;
  return CreateShmTransport(so);
}

TransportFactory TransportFactoryFor(const dds::ParticipantOptions* dds) {
  return [dds](const std::string& attempt_id, int rank, int64_t lease_ms) {
    return CreateAttemptTransport(dds, attempt_id, rank, lease_ms);
  };
}

}  // namespace wla3::collective
