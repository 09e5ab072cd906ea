#include "wla3/jobs/control_idl.h"

namespace wla3::jobs {

namespace ctl = ::wla3::control;

ctl::WorkerStatus ToIdl(const WorkerStatusMsg& m) {
  ctl::WorkerStatus o;
  o.worker_id(m.worker_id);
  o.version(m.version);
  o.host(m.host);
  o.cores(m.cores);
  o.pid(m.pid);
  o.state(m.state);
  o.job_id(m.job_id);
  o.attempt_id(m.attempt_id);
  o.stage_index(m.stage_index);
  o.rank(m.rank);
  o.started_ms(m.started_ms);
  o.updated_ms(m.updated_ms);
  return o;
}
WorkerStatusMsg FromIdl(const ctl::WorkerStatus& i) {
  WorkerStatusMsg m;
  m.worker_id = i.worker_id();
  m.version = i.version();
  m.host = i.host();
  m.cores = i.cores();
  m.pid = i.pid();
  m.state = i.state();
  m.job_id = i.job_id();
  m.attempt_id = i.attempt_id();
  m.stage_index = i.stage_index();
  m.rank = i.rank();
  m.started_ms = i.started_ms();
  m.updated_ms = i.updated_ms();
  return m;
}

ctl::Assignment ToIdl(const AssignmentMsg& m) {
  ctl::Assignment o;
  o.worker_id(m.worker_id);
  o.version(m.version);
  o.action(m.action);
  o.attempt_id(m.attempt_id);
  o.job_id(m.job_id);
  o.stage_index(m.stage_index);
  o.stage_name(m.stage_name);
  o.stage_kind(m.stage_kind);
  o.options_json(m.options_json);
  o.rank(m.rank);
  o.world(m.world);
  o.generation(m.generation);
  o.peers(m.peers);
  o.seed(m.seed);
  o.artifact_dir(m.artifact_dir);
  o.resume_path(m.resume_path);
  o.resume_step(m.resume_step);
  o.issued_ms(m.issued_ms);
  return o;
}
AssignmentMsg FromIdl(const ctl::Assignment& i) {
  AssignmentMsg m;
  m.worker_id = i.worker_id();
  m.version = i.version();
  m.action = i.action();
  m.attempt_id = i.attempt_id();
  m.job_id = i.job_id();
  m.stage_index = i.stage_index();
  m.stage_name = i.stage_name();
  m.stage_kind = i.stage_kind();
  m.options_json = i.options_json();
  m.rank = i.rank();
  m.world = i.world();
  m.generation = i.generation();
  m.peers = i.peers();
  m.seed = i.seed();
  m.artifact_dir = i.artifact_dir();
  m.resume_path = i.resume_path();
  m.resume_step = i.resume_step();
  m.issued_ms = i.issued_ms();
  return m;
}

ctl::AttemptReport ToIdl(const AttemptReportMsg& m) {
  ctl::AttemptReport o;
  o.attempt_id(m.attempt_id);
  o.rank(m.rank);
  o.version(m.version);
  o.worker_id(m.worker_id);
  o.job_id(m.job_id);
  o.stage_index(m.stage_index);
  o.state(m.state);
  o.step(m.step);
  o.total(m.total);
  o.unit(m.unit);
  o.metrics_json(m.metrics_json);
  o.result_json(m.result_json);
  o.message(m.message);
  o.checkpoint_path(m.checkpoint_path);
  o.checkpoint_step(m.checkpoint_step);
  o.updated_ms(m.updated_ms);
  return o;
}
AttemptReportMsg FromIdl(const ctl::AttemptReport& i) {
  AttemptReportMsg m;
  m.attempt_id = i.attempt_id();
  m.rank = i.rank();
  m.version = i.version();
  m.worker_id = i.worker_id();
  m.job_id = i.job_id();
  m.stage_index = i.stage_index();
  m.state = i.state();
  m.step = i.step();
  m.total = i.total();
  m.unit = i.unit();
  m.metrics_json = i.metrics_json();
  m.result_json = i.result_json();
  m.message = i.message();
  m.checkpoint_path = i.checkpoint_path();
  m.checkpoint_step = i.checkpoint_step();
  m.updated_ms = i.updated_ms();
  return m;
}

ctl::JobState ToIdl(const JobStateMsg& m) {
  ctl::JobState o;
  o.job_id(m.job_id);
  o.version(m.version);
  o.name(m.name);
  o.state(m.state);
  o.stage_index(m.stage_index);
  o.stage_count(m.stage_count);
  o.stage_name(m.stage_name);
  o.stage_state(m.stage_state);
  o.step(m.step);
  o.total(m.total);
  o.unit(m.unit);
  o.rate(m.rate);
  o.metrics_json(m.metrics_json);
  o.message(m.message);
  o.result_json(m.result_json);
  o.seq(m.seq);
  o.updated_ms(m.updated_ms);
  return o;
}
JobStateMsg FromIdl(const ctl::JobState& i) {
  JobStateMsg m;
  m.job_id = i.job_id();
  m.version = i.version();
  m.name = i.name();
  m.state = i.state();
  m.stage_index = i.stage_index();
  m.stage_count = i.stage_count();
  m.stage_name = i.stage_name();
  m.stage_state = i.stage_state();
  m.step = i.step();
  m.total = i.total();
  m.unit = i.unit();
  m.rate = i.rate();
  m.metrics_json = i.metrics_json();
  m.message = i.message();
  m.result_json = i.result_json();
  m.seq = i.seq();
  m.updated_ms = i.updated_ms();
  return m;
}

ctl::ControlRequest ToIdl(const ControlRequestMsg& m) {
  ctl::ControlRequest o;
  o.request_id(m.request_id);
  o.client_id(m.client_id);
  o.version(m.version);
  o.op(m.op);
  o.job_id(m.job_id);
  o.spec_name(m.spec_name);
  o.spec_text(m.spec_text);
  o.args_json(m.args_json);
  return o;
}
ControlRequestMsg FromIdl(const ctl::ControlRequest& i) {
  ControlRequestMsg m;
  m.request_id = i.request_id();
  m.client_id = i.client_id();
  m.version = i.version();
  m.op = i.op();
  m.job_id = i.job_id();
  m.spec_name = i.spec_name();
  m.spec_text = i.spec_text();
  m.args_json = i.args_json();
  return m;
}

ctl::ControlReply ToIdl(const ControlReplyMsg& m) {
  ctl::ControlReply o;
  o.request_id(m.request_id);
  o.client_id(m.client_id);
  o.version(m.version);
  o.code(m.code);
  o.message(m.message);
  o.body_json(m.body_json);
  return o;
}
ControlReplyMsg FromIdl(const ctl::ControlReply& i) {
  ControlReplyMsg m;
  m.request_id = i.request_id();
  m.client_id = i.client_id();
  m.version = i.version();
  m.code = i.code();
  m.message = i.message();
  m.body_json = i.body_json();
  return m;
}

ctl::EchoRequest ToIdl(const EchoRequestMsg& m) {
  ctl::EchoRequest o;
  o.request_id(m.request_id);
  o.client_id(m.client_id);
  o.version(m.version);
  o.echo_payload(m.echo_payload);
  o.payload(m.payload);
  return o;
}
EchoRequestMsg FromIdl(const ctl::EchoRequest& i) {
  EchoRequestMsg m;
  m.request_id = i.request_id();
  m.client_id = i.client_id();
  m.version = i.version();
  m.echo_payload = i.echo_payload();
  m.payload = i.payload();
  return m;
}

ctl::EchoReply ToIdl(const EchoReplyMsg& m) {
  ctl::EchoReply o;
  o.request_id(m.request_id);
  o.client_id(m.client_id);
  o.version(m.version);
  o.received_bytes(m.received_bytes);
  o.payload(m.payload);
  return o;
}
EchoReplyMsg FromIdl(const ctl::EchoReply& i) {
  EchoReplyMsg m;
  m.request_id = i.request_id();
  m.client_id = i.client_id();
  m.version = i.version();
  m.received_bytes = i.received_bytes();
  m.payload = i.payload();
  return m;
}

}  // namespace wla3::jobs
