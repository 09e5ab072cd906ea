// The DDS QoS of the collective's DDS transport (dds_transport.cc): its own participant
// (UDP with large socket buffers, plus shared memory on one host; security when set),
// the chunk streams (reliable, keep-all, bounded by the stream depth, data-sharing on one
// host) and the presence heartbeats (keep-last with a liveliness lease). Pure functions
// of the options; why each value is what it is, is said beside it in qos.cc.
#pragma once

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>

#include <cstdint>

#include "wla3/collective/transport/dds.h"

namespace wla3::collective::dds_qos {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::Duration_t;

Duration_t Millis(int64_t ms);

// The participant a transport makes when DdsTransportOptions::participant is null, with
// the RTPS participant id `participant_id` (dds::DrawParticipantId).
fdds::DomainParticipantQos ParticipantQos(const DdsTransportOptions& o, bool shm,
                                          int participant_id);
// A chunk stream's writer and reader, `depth` samples deep (the reader twice as deep).
fdds::DataWriterQos ChunkWriterQos(int depth, bool shm);
fdds::DataReaderQos ChunkReaderQos(int depth, bool shm);
// The presence heartbeats, with a DDS liveliness lease of `lease_ms`.
fdds::DataWriterQos PresenceWriterQos(int64_t lease_ms);
fdds::DataReaderQos PresenceReaderQos(int64_t lease_ms);

}  // namespace wla3::collective::dds_qos
