// The control-plane messages (control_messages.h) as the DDS types of idl/control.idl,
// and back: one pair of conversions per type, each copying every field. The DDS
// transport uses them on every sample it sends and receives; the fuzz targets use them to
// feed decoded samples to the coordinator's handlers as the transport does.
#pragma once

#include "wla3/jobs/control_messages.h"
#include "wla3_idl/control.h"

namespace wla3::jobs {

::wla3::control::WorkerStatus ToIdl(const WorkerStatusMsg& m);
WorkerStatusMsg FromIdl(const ::wla3::control::WorkerStatus& i);

::wla3::control::Assignment ToIdl(const AssignmentMsg& m);
AssignmentMsg FromIdl(const ::wla3::control::Assignment& i);

::wla3::control::AttemptReport ToIdl(const AttemptReportMsg& m);
AttemptReportMsg FromIdl(const ::wla3::control::AttemptReport& i);

::wla3::control::JobState ToIdl(const JobStateMsg& m);
JobStateMsg FromIdl(const ::wla3::control::JobState& i);

::wla3::control::ControlRequest ToIdl(const ControlRequestMsg& m);
ControlRequestMsg FromIdl(const ::wla3::control::ControlRequest& i);

::wla3::control::ControlReply ToIdl(const ControlReplyMsg& m);
ControlReplyMsg FromIdl(const ::wla3::control::ControlReply& i);

::wla3::control::EchoRequest ToIdl(const EchoRequestMsg& m);
EchoRequestMsg FromIdl(const ::wla3::control::EchoRequest& i);

::wla3::control::EchoReply ToIdl(const EchoReplyMsg& m);
EchoReplyMsg FromIdl(const ::wla3::control::EchoReply& i);

}  // namespace wla3::jobs
