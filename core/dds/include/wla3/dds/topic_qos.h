// What a topic needs intrinsically, set in code (transports come from the XML profile).
#pragma once

#include <cstdint>

namespace wla3::dds {

struct TopicQos {
  // Reliable delivery with retransmission; false: best effort (sensor-like streams).
  bool reliable = true;
  // Late-joining readers receive the last `history_depth` samples per instance.
  bool transient_local = false;
  // Keep-last depth per instance. 0 means keep-all (bounded by max_samples).
  int history_depth = 1;
  // Upper bound on samples held (0: unlimited). Keep-all topics should set it.
  int max_samples = 0;
  // Upper bound on instances (keys) held (0: unlimited). Fast DDS's own default is 10,
  // which silently drops every sample of an 11th key: a coordinator would stop hearing
  // attempt reports after ten (attempt, rank) pairs. A keyed topic that must bound its
  // memory sets this and disposes the instances it is done with.
  int max_instances = 0;
  // Writer liveliness lease (AUTOMATIC kind). Unit: ms. 0: infinite. A reader's lease
  // must be >= the writer's for them to match, so readers that track liveliness use
  // the same value.
  int64_t liveliness_lease_ms = 0;
  // Expected period between samples of an instance. Unit: ms. 0: none.
  int64_t deadline_ms = 0;
  // How long write() may block on a full reliable history. Unit: ms.
  int64_t max_blocking_ms = 100;
  // Upper bound on one sample's serialized size (CDR with its 4-byte encapsulation).
  // Unit: bytes. 0: none beyond what the transport reassembles. A reader refuses a larger
  // sample from any writer before it is reassembled (its history is preallocated at this
  // size: Fast DDS logs "Change payload size ... is larger than the history payload
  // size"), and Writer::Write refuses one naming the bound. It is a property of the type
  // within a participant: every topic of one type in one participant has the same bound.
  // REQUIRES: 0 <= max_sample_bytes < 2^31.
  int64_t max_sample_bytes = 0;
};

}  // namespace wla3::dds
