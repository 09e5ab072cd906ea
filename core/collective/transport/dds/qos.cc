#include "qos.h"

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

#include <algorithm>
#include <memory>

#include "wla3/dds/security.h"

namespace wla3::collective::dds_qos {

Duration_t Millis(int64_t ms) {
  return Duration_t(static_cast<int32_t>(ms / 1000), static_cast<uint32_t>((ms % 1000) * 1000000));
}

fdds::DomainParticipantQos ParticipantQos(const DdsTransportOptions& o, bool shm,
                                          int participant_id) {
  fdds::DomainParticipantQos pq;
  pq.name("wla3-collective-m" + std::to_string(o.member));
  pq.transport().use_builtin_transports = false;
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->sendBufferSize = 8 << 20;
  udp->receiveBufferSize = 8 << 20;
  if (shm) {
    udp->interfaceWhiteList.push_back("127.0.0.1");
    auto memory = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
    memory->segment_size(8 << 20);
    pq.transport().user_transports.push_back(memory);
  } else {
    for (const std::string& ip : o.interfaces) udp->interfaceWhiteList.push_back(ip);
  }
  pq.transport().user_transports.push_back(udp);
  pq.transport().send_socket_buffer_size = 8 << 20;
  pq.transport().listen_socket_buffer_size = 8 << 20;
  auto& disc = pq.wire_protocol().builtin.discovery_config;
  disc.leaseDuration = Millis(o.participant_lease_ms);
  disc.leaseDuration_announcementperiod = Millis(std::max<int64_t>(50, o.participant_lease_ms / 4));
  if (!o.security_dir.empty()) {
    for (const auto& [name, value] : dds::SecurityProperties(o.security_dir, o.identity))
      pq.properties().properties().emplace_back(name, value);
  }
  pq.wire_protocol().participant_id = participant_id;
  return pq;
}

fdds::DataWriterQos ChunkWriterQos(int depth, bool shm) {
  fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
  q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  // Send loops on this until its own deadline, so the wait stays bounded.
  q.reliability().max_blocking_time = Millis(20);
  // Transient-local: a reader that matches after the writer's first chunks still gets
  // them from the history (a data-sharing reader that matches late otherwise starts
  // after them). What it gets from an older generation is dropped by generation.
  q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  q.resource_limits().max_samples = depth;
  q.resource_limits().max_instances = 1;
  q.resource_limits().max_samples_per_instance = depth;
  q.resource_limits().allocated_samples = depth;
  // Slots beyond the history: a slot acknowledged at the reader's take() is not reused
  // while the reader may still hold it (PLATFORM.md, data-sharing overwrite hazard).
  q.resource_limits().extra_samples = 2 * depth + 1;
  q.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
  // A lost datagram (a full socket buffer, a shaped link) is repaired after the next
  // heartbeat: send them often, and answer NACKs at once (defaults: 3 s, 5 ms).
  q.reliable_writer_qos().times.heartbeatPeriod = Millis(20);
  q.reliable_writer_qos().times.nackResponseDelay = Millis(0);
  if (shm) {
    q.data_sharing().automatic();
  } else {
    q.data_sharing().off();
  }
  // Samples are sent whole; a retransmission of one lost fragment is cheap.
  q.endpoint().history_memory_policy =
      eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  return q;
}

fdds::DataReaderQos ChunkReaderQos(int depth, bool shm) {
  fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
  q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  // Deeper than the writer's history, or reliable large samples are rejected and
  // resent (PLATFORM.md).
  q.resource_limits().max_samples = 2 * depth;
  q.resource_limits().max_instances = 1;
  q.resource_limits().max_samples_per_instance = 2 * depth;
  q.resource_limits().allocated_samples = 2 * depth;
  if (shm) {
    q.data_sharing().automatic();
  } else {
    q.data_sharing().off();
  }
  q.endpoint().history_memory_policy =
      eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  q.reliable_reader_qos().times.heartbeatResponseDelay = Millis(0);
  return q;
}

fdds::DataWriterQos PresenceWriterQos(int64_t lease_ms) {
  fdds::DataWriterQos wq = fdds::DATAWRITER_QOS_DEFAULT;
  wq.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  wq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  wq.history().depth = 1;
  wq.liveliness().kind = fdds::AUTOMATIC_LIVELINESS_QOS;
  wq.liveliness().lease_duration = Millis(lease_ms);
  wq.liveliness().announcement_period = Millis(std::max<int64_t>(20, lease_ms / 4));
  wq.data_sharing().off();
  return wq;
}

fdds::DataReaderQos PresenceReaderQos(int64_t lease_ms) {
  fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;
  rq.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  rq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  rq.history().depth = 256;
  rq.liveliness().kind = fdds::AUTOMATIC_LIVELINESS_QOS;
  rq.liveliness().lease_duration = Millis(lease_ms);
  rq.data_sharing().off();
  return rq;
}

}  // namespace wla3::collective::dds_qos
