// `wla3 topic list|echo|hz`: the robot and policy topics (docs/topics.md) from the command
// line, in the manner of `ros2 topic`, on the participant the process flags make
// (--domain, --profile, --discovery-server, ...).
//
//   list         every robot and policy topic with its registered type name and the
//                writers and readers discovered on it within --window-s
//   echo TOPIC   its samples as JSON lines as they arrive (images as camera, size,
//                encoding and byte count; a chunk's actions as its valid rows and
//                columns), --count of them or until --timeout-s
//   hz TOPIC     how often samples arrive over --window-s: rate and period statistics
//
// The probe's readers ask for the least each writer offers (best effort, volatile), so
// that they match every writer; `echo` asks for reliable, transient-local where a writer
// keeps history for late joiners (policy status, episode results), so that a late echo
// still prints the last status, while `hz` counts new samples only. `list` counts
// readers with a writer that never writes, and leaves its own endpoints out of both
// counts. Exit codes: 0, 3 (nothing arrived within the
// bound: the message says how many writers were matched), 4 (unknown topic).
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "wla3/dds/participant.h"

namespace wla3::cli {

struct TopicOptions {
  double window_s = 2;    // list, hz: how long to listen. Unit: s. REQUIRES: > 0
  int count = 0;          // echo: stop after this many samples; 0: until timeout_s
  double timeout_s = 10;  // echo: stop after this long in any case. Unit: s. REQUIRES: > 0
  bool json = false;      // list, hz: one JSON object instead of text
};

// The topics the command knows, in docs/topics.md's order.
std::vector<std::string> KnownTopics();

int TopicList(dds::Participant& participant, const TopicOptions& options, std::ostream& out,
              std::ostream& err);
int TopicEcho(dds::Participant& participant, const std::string& topic, const TopicOptions& options,
              std::ostream& out, std::ostream& err);
int TopicHz(dds::Participant& participant, const std::string& topic, const TopicOptions& options,
            std::ostream& out, std::ostream& err);

}  // namespace wla3::cli
