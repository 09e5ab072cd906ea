#include "wla3/coordinator/job_store.h"

#include <sqlite3.h>

#include <utility>

#include "sqlite_statement.h"
#include "wla3/common/check.h"

namespace wla3::coordinator {
namespace {

using store_sql::Stmt;
using store_sql::StoreName;

constexpr int kSchemaVersion = 1;

constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS jobs(
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT UNIQUE NOT NULL,
  name TEXT NOT NULL,
  spec_name TEXT NOT NULL,
  spec_yaml TEXT NOT NULL,
  client_request TEXT,
  state TEXT NOT NULL,
  message TEXT NOT NULL DEFAULT '',
  result_json TEXT NOT NULL DEFAULT '',
  created_ms INTEGER NOT NULL,
  updated_ms INTEGER NOT NULL,
  ended_ms INTEGER NOT NULL DEFAULT 0);
CREATE UNIQUE INDEX IF NOT EXISTS jobs_by_request ON jobs(client_request)
  WHERE client_request IS NOT NULL AND client_request != '';
CREATE TABLE IF NOT EXISTS stages(
  job_id TEXT NOT NULL, idx INTEGER NOT NULL, name TEXT NOT NULL, kind TEXT NOT NULL,
  state TEXT NOT NULL, world_min INTEGER NOT NULL, world_max INTEGER NOT NULL,
  max_attempts INTEGER NOT NULL, attempts_used INTEGER NOT NULL,
  attempts_started INTEGER NOT NULL, options_json TEXT NOT NULL,
  checkpoint_interval INTEGER NOT NULL, step INTEGER NOT NULL, total INTEGER NOT NULL,
  unit TEXT NOT NULL, metrics_json TEXT NOT NULL, result_json TEXT NOT NULL,
  message TEXT NOT NULL, checkpoint_path TEXT NOT NULL, checkpoint_step INTEGER NOT NULL,
  started_ms INTEGER NOT NULL, ended_ms INTEGER NOT NULL,
  PRIMARY KEY(job_id, idx));
CREATE TABLE IF NOT EXISTS attempts(
  id TEXT PRIMARY KEY, job_id TEXT NOT NULL, stage_idx INTEGER NOT NULL,
  number INTEGER NOT NULL, generation INTEGER NOT NULL, state TEXT NOT NULL,
  message TEXT NOT NULL, started_ms INTEGER NOT NULL, ended_ms INTEGER NOT NULL);
CREATE INDEX IF NOT EXISTS attempts_by_job ON attempts(job_id);
CREATE TABLE IF NOT EXISTS attempt_ranks(
  attempt_id TEXT NOT NULL, rank INTEGER NOT NULL, worker_id TEXT NOT NULL,
  state TEXT NOT NULL, step INTEGER NOT NULL, total INTEGER NOT NULL,
  metrics_json TEXT NOT NULL, result_json TEXT NOT NULL, message TEXT NOT NULL,
  PRIMARY KEY(attempt_id, rank));
CREATE TABLE IF NOT EXISTS artifacts(
  job_id TEXT NOT NULL, stage_idx INTEGER NOT NULL, attempt_id TEXT NOT NULL,
  kind TEXT NOT NULL, path TEXT NOT NULL, sha256 TEXT NOT NULL, size INTEGER NOT NULL,
  producer TEXT NOT NULL, created_ms INTEGER NOT NULL, PRIMARY KEY(job_id, path));
CREATE TABLE IF NOT EXISTS events(
  seq INTEGER PRIMARY KEY AUTOINCREMENT, job_id TEXT NOT NULL, time_ms INTEGER NOT NULL,
  kind TEXT NOT NULL, message TEXT NOT NULL);
CREATE INDEX IF NOT EXISTS events_by_job ON events(job_id, seq);
CREATE TABLE IF NOT EXISTS metrics(
  job_id TEXT NOT NULL, stage_idx INTEGER NOT NULL, step INTEGER NOT NULL,
  time_ms INTEGER NOT NULL, metrics_json TEXT NOT NULL,
  PRIMARY KEY(job_id, stage_idx, step));
)sql";

// "job store PATH", so that an error such as a full disk names the file it could not write.
JobRecord ReadJob(Stmt& s) {
  JobRecord j;
  j.seq = s.Int(0);
  j.id = s.Text(1);
  j.name = s.Text(2);
  j.spec_name = s.Text(3);
  j.spec_yaml = s.Text(4);
  j.client_request = s.Text(5);
  j.state = s.Text(6);
  j.message = s.Text(7);
  j.result_json = s.Text(8);
  j.created_ms = s.Int(9);
  j.updated_ms = s.Int(10);
  j.ended_ms = s.Int(11);
  return j;
}
constexpr const char* kJobColumns =
    "seq, id, name, spec_name, spec_yaml, client_request, state, message, result_json, "
    "created_ms, updated_ms, ended_ms";

constexpr const char* kAttemptColumns =
    "id, job_id, stage_idx, number, generation, state, message, started_ms, ended_ms";

}  // namespace

bool IsTerminalJobState(const std::string& state) {
  return state == kJobSucceeded || state == kJobFailed || state == kJobCancelled;
}

Expected<std::unique_ptr<JobStore>> JobStore::Open(const std::string& path) {
  sqlite3* db = nullptr;
  int rc =
      sqlite3_open_v2(path.c_str(), &db,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return Status::IoError("job store " + path + ": cannot open: " + msg);
  }
  sqlite3_busy_timeout(db, 5000);
  std::unique_ptr<JobStore> store(new JobStore(db));
  // WAL with synchronous=NORMAL: a kill -9 of the coordinator loses no committed
  // transaction (the WAL is written before COMMIT returns), readers never block the
  // writer, and commits do not wait for an fsync each (a power cut may lose the last
  // few; FULL would avoid that at one fsync per commit).
  Status s = store->Exec(
      "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL; "
      "PRAGMA foreign_keys=ON;");
  if (!s.ok()) return s.WithContext("job store " + path);
  s = store->Exec(kSchema);
  if (!s.ok()) {
    return Status::Corruption("job store " + path + ": not a wla3 job store (" + s.message() + ")");
  }
  {
    Stmt q(db, "SELECT value FROM meta WHERE key='schema_version'");
    WLA3_RETURN_IF_ERROR(q.Prepared());
    WLA3_ASSIGN_OR_RETURN(bool row, q.Step());
    if (row) {
      int v = std::stoi(q.Text(0));
      if (v > kSchemaVersion)
        return Status::Corruption("job store " + path + ": schema version " + std::to_string(v) +
                                  " is newer than this build's " + std::to_string(kSchemaVersion) +
                                  "; use a newer wla3");
    } else {
      Stmt ins(db, "INSERT INTO meta(key, value) VALUES('schema_version', ?)");
      WLA3_RETURN_IF_ERROR(ins.Prepared());
      WLA3_RETURN_IF_ERROR(ins.Bind(std::to_string(kSchemaVersion)).Run());
    }
  }
  return store;
}

JobStore::~JobStore() { sqlite3_close(db_); }

Status JobStore::Exec(const char* sql) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  return ExecLocked(sql);
}

Status JobStore::ExecLocked(const char* sql) {
  char* err = nullptr;
  int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &err);
  if (rc == SQLITE_OK) return Status::Ok();
  std::string msg = err ? err : sqlite3_errmsg(db_);
  sqlite3_free(err);
  return Status::IoError(StoreName(db_) + ": " + msg);
}

Status JobStore::Transaction(const std::function<Status()>& fn) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  if (txn_depth_ > 0) {
    ++txn_depth_;
    Status s = fn();
    --txn_depth_;
    return s;
  }
  WLA3_RETURN_IF_ERROR(ExecLocked("BEGIN IMMEDIATE"));
  ++txn_depth_;
  Status s = fn();
  --txn_depth_;
  if (!s.ok()) {
    (void)ExecLocked("ROLLBACK");
    return s;
  }
  Status c = ExecLocked("COMMIT");
  if (!c.ok()) (void)ExecLocked("ROLLBACK");
  return c;
}

Expected<JobRecord> JobStore::CreateJob(const jobs::JobSpec& spec, const std::string& spec_name,
                                        const std::string& spec_yaml,
                                        const std::string& client_request, int64_t now_ms) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  JobRecord out;
  Status s = Transaction([&]() -> Status {
    if (!client_request.empty()) {
      Stmt q(
          db_,
          (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE client_request = ?").c_str());
      WLA3_RETURN_IF_ERROR(q.Prepared());
      q.Bind(client_request);
      WLA3_ASSIGN_OR_RETURN(bool row, q.Step());
      if (row) {
        out = ReadJob(q);
        return Status::Ok();
      }
    }
    // The id derives from the row's own sequence number, so ids never repeat even
    // across restarts (AUTOINCREMENT never reuses a value).
    Stmt ins(db_,
             "INSERT INTO jobs(id, name, spec_name, spec_yaml, client_request, state, "
             "created_ms, updated_ms) VALUES('', ?, ?, ?, ?, ?, ?, ?)");
    WLA3_RETURN_IF_ERROR(ins.Prepared());
    ins.Bind(spec.name)
        .Bind(spec_name)
        .Bind(spec_yaml)
        .BindNullIfEmpty(client_request)
        .Bind(std::string(kJobQueued))
        .Bind(now_ms)
        .Bind(now_ms);
    WLA3_RETURN_IF_ERROR(ins.Run());
    int64_t seq = sqlite3_last_insert_rowid(db_);
    std::string id = "job-" + std::to_string(seq);
    Stmt upd(db_, "UPDATE jobs SET id = ? WHERE seq = ?");
    WLA3_RETURN_IF_ERROR(upd.Prepared());
    WLA3_RETURN_IF_ERROR(upd.Bind(id).Bind(seq).Run());
    for (size_t i = 0; i < spec.pipeline.size(); ++i) {
      const jobs::StageSpec& st = spec.pipeline[i];
      StageRecord r;
      r.job_id = id;
      r.index = int(i);
      r.name = st.name;
      r.kind = st.kind;
      r.world_min = st.world.min;
      r.world_max = st.world.max;
      r.max_attempts = st.max_attempts;
      r.options_json = st.options.ToJson();
      r.checkpoint_interval = st.checkpoint_interval;
      const jobs::StageSchema* schema = jobs::FindStageSchema(st.kind);
      r.unit = schema ? schema->step_unit : "step";
      Stmt si(db_,
              "INSERT INTO stages(job_id, idx, name, kind, state, world_min, world_max, "
              "max_attempts, attempts_used, attempts_started, options_json, "
              "checkpoint_interval, step, total, unit, metrics_json, result_json, message, "
              "checkpoint_path, checkpoint_step, started_ms, ended_ms) "
              "VALUES(?,?,?,?,?,?,?,?,0,0,?,?,0,0,?,'{}','','','',0,0,0)");
      WLA3_RETURN_IF_ERROR(si.Prepared());
      si.Bind(r.job_id)
          .Bind(r.index)
          .Bind(r.name)
          .Bind(r.kind)
          .Bind(r.state)
          .Bind(r.world_min)
          .Bind(r.world_max)
          .Bind(r.max_attempts)
          .Bind(r.options_json)
          .Bind(r.checkpoint_interval)
          .Bind(r.unit);
      WLA3_RETURN_IF_ERROR(si.Run());
    }
    WLA3_RETURN_IF_ERROR(AddEvent(id, "submitted",
                                  "job " + spec.name + " submitted from " + spec_name + " (" +
                                      std::to_string(spec.pipeline.size()) + " stages)",
                                  now_ms));
    WLA3_ASSIGN_OR_RETURN(out, GetJob(id));
    return Status::Ok();
  });
  if (!s.ok()) return s;
  return out;
}

Expected<JobRecord> JobStore::GetJob(const std::string& id) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  Stmt q(db_, (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?").c_str());
  WLA3_RETURN_IF_ERROR(q.Prepared());
  q.Bind(id);
  WLA3_ASSIGN_OR_RETURN(bool row, q.Step());
  if (!row) return Status::NotFound("no job " + id);
  return ReadJob(q);
}

Expected<std::vector<JobRecord>> JobStore::ListJobs(int limit, bool active_only) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  std::string sql = std::string("SELECT ") + kJobColumns + " FROM jobs";
  if (active_only) sql += " WHERE state IN ('queued', 'running')";
  sql += " ORDER BY seq DESC";
  if (limit > 0) sql += " LIMIT " + std::to_string(limit);
  Stmt q(db_, sql.c_str());
  WLA3_RETURN_IF_ERROR(q.Prepared());
  std::vector<JobRecord> out;
  for (;;) {
    WLA3_ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    out.push_back(ReadJob(q));
  }
  return out;
}

Expected<std::map<std::string, int64_t>> JobStore::CountJobsByState() {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  Stmt q(db_, "SELECT state, COUNT(*) FROM jobs GROUP BY state");
  WLA3_RETURN_IF_ERROR(q.Prepared());
  std::map<std::string, int64_t> out;
  for (;;) {
    WLA3_ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    out[q.Text(0)] = q.Int(1);
  }
  return out;
}

Status JobStore::UpdateJob(const JobRecord& j) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  Stmt q(db_,
         "UPDATE jobs SET state=?, message=?, result_json=?, updated_ms=?, ended_ms=? "
         "WHERE id=?");
  WLA3_RETURN_IF_ERROR(q.Prepared());
  q.Bind(j.state)
      .Bind(j.message)
      .Bind(j.result_json)
      .Bind(j.updated_ms)
      .Bind(j.ended_ms)
      .Bind(j.id);
  WLA3_RETURN_IF_ERROR(q.Run());
  if (sqlite3_changes(db_) != 1) return Status::NotFound("no job " + j.id);
  return Status::Ok();
}

Expected<std::vector<StageRecord>> JobStore::GetStages(const std::string& job_id) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  Stmt q(db_,
         "SELECT job_id, idx, name, kind, state, world_min, world_max, max_attempts, "
         "attempts_used, attempts_started, options_json, checkpoint_interval, step, total, "
         "unit, metrics_json, result_json, message, checkpoint_path, checkpoint_step, "
         "started_ms, ended_ms FROM stages WHERE job_id = ? ORDER BY idx");
  WLA3_RETURN_IF_ERROR(q.Prepared());
  q.Bind(job_id);
  std::vector<StageRecord> out;
  for (;;) {
    WLA3_ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    StageRecord r;
    r.job_id = q.Text(0);
    r.index = int(q.Int(1));
    r.name = q.Text(2);
    r.kind = q.Text(3);
    r.state = q.Text(4);
    r.world_min = int(q.Int(5));
    r.world_max = int(q.Int(6));
    r.max_attempts = int(q.Int(7));
    r.attempts_used = int(q.Int(8));
    r.attempts_started = int(q.Int(9));
    r.options_json = q.Text(10);
    r.checkpoint_interval = q.Int(11);
    r.step = q.Int(12);
    r.total = q.Int(13);
    r.unit = q.Text(14);
    r.metrics_json = q.Text(15);
    r.result_json = q.Text(16);
    r.message = q.Text(17);
    r.checkpoint_path = q.Text(18);
    r.checkpoint_step = q.Int(19);
    r.started_ms = q.Int(20);
    r.ended_ms = q.Int(21);
    out.push_back(std::move(r));
  }
  return out;
}

Status JobStore::UpdateStage(const StageRecord& r) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  Stmt q(db_,
         "UPDATE stages SET state=?, attempts_used=?, attempts_started=?, step=?, total=?, "
         "unit=?, metrics_json=?, result_json=?, message=?, checkpoint_path=?, "
         "checkpoint_step=?, started_ms=?, ended_ms=? WHERE job_id=? AND idx=?");
  WLA3_RETURN_IF_ERROR(q.Prepared());
  q.Bind(r.state)
      .Bind(r.attempts_used)
      .Bind(r.attempts_started)
      .Bind(r.step)
      .Bind(r.total)
      .Bind(r.unit)
      .Bind(r.metrics_json)
      .Bind(r.result_json)
      .Bind(r.message)
      .Bind(r.checkpoint_path)
      .Bind(r.checkpoint_step)
      .Bind(r.started_ms)
      .Bind(r.ended_ms)
      .Bind(r.job_id)
      .Bind(r.index);
  WLA3_RETURN_IF_ERROR(q.Run());
  if (sqlite3_changes(db_) != 1)
    return Status::NotFound("no stage " + std::to_string(r.index) + " of job " + r.job_id);
  return Status::Ok();
}

Status JobStore::InsertAttempt(const AttemptRecord& a) {
  return Transaction([&]() -> Status {
    Stmt q(db_,
           (std::string("INSERT INTO attempts(") + kAttemptColumns + ") VALUES(?,?,?,?,?,?,?,?,?)")
               .c_str());
    WLA3_RETURN_IF_ERROR(q.Prepared());
    q.Bind(a.id)
        .Bind(a.job_id)
        .Bind(a.stage_index)
        .Bind(a.number)
        .Bind(a.generation)
        .Bind(a.state)
        .Bind(a.message)
        .Bind(a.started_ms)
        .Bind(a.ended_ms);
    WLA3_RETURN_IF_ERROR(q.Run());
    for (const RankRecord& r : a.ranks) {
      Stmt ri(db_,
              "INSERT INTO attempt_ranks(attempt_id, rank, worker_id, state, step, total, "
              "metrics_json, result_json, message) VALUES(?,?,?,?,?,?,?,?,?)");
      WLA3_RETURN_IF_ERROR(ri.Prepared());
      ri.Bind(a.id)
          .Bind(r.rank)
          .Bind(r.worker_id)
          .Bind(r.state)
          .Bind(r.step)
          .Bind(r.total)
          .Bind(r.metrics_json)
          .Bind(r.result_json)
          .Bind(r.message);
      WLA3_RETURN_IF_ERROR(ri.Run());
    }
    return Status::Ok();
  });
}

Status JobStore::UpdateAttempt(const AttemptRecord& a) {
  return Transaction([&]() -> Status {
    Stmt q(db_, "UPDATE attempts SET state=?, message=?, ended_ms=? WHERE id=?");
    WLA3_RETURN_IF_ERROR(q.Prepared());
    q.Bind(a.state).Bind(a.message).Bind(a.ended_ms).Bind(a.id);
    WLA3_RETURN_IF_ERROR(q.Run());
    if (sqlite3_changes(db_) != 1) return Status::NotFound("no attempt " + a.id);
    for (const RankRecord& r : a.ranks) {
      Stmt ru(db_,
              "UPDATE attempt_ranks SET state=?, step=?, total=?, metrics_json=?, "
              "result_json=?, message=? WHERE attempt_id=? AND rank=?");
      WLA3_RETURN_IF_ERROR(ru.Prepared());
      ru.Bind(r.state)
          .Bind(r.step)
          .Bind(r.total)
          .Bind(r.metrics_json)
          .Bind(r.result_json)
          .Bind(r.message)
          .Bind(a.id)
          .Bind(r.rank);
      WLA3_RETURN_IF_ERROR(ru.Run());
    }
    return Status::Ok();
  });
}

namespace {
Status LoadRanks(sqlite3* db, AttemptRecord& a) {
  Stmt q(db,
         "SELECT rank, worker_id, state, step, total, metrics_json, result_json, message "
         "FROM attempt_ranks WHERE attempt_id = ? ORDER BY rank");
  WLA3_RETURN_IF_ERROR(q.Prepared());
  q.Bind(a.id);
  for (;;) {
    WLA3_ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    RankRecord r;
    r.attempt_id = a.id;
    r.rank = int(q.Int(0));
    r.worker_id = q.Text(1);
    r.state = q.Text(2);
    r.step = q.Int(3);
    r.total = q.Int(4);
    r.metrics_json = q.Text(5);
    r.result_json = q.Text(6);
    r.message = q.Text(7);
    a.ranks.push_back(std::move(r));
  }
  return Status::Ok();
}

Expected<std::vector<AttemptRecord>> QueryAttempts(sqlite3* db, const std::string& where,
                                                   const std::string* bind) {
  Stmt q(db, (std::string("SELECT ") + kAttemptColumns + " FROM attempts WHERE " + where +
              " ORDER BY started_ms, id")
                 .c_str());
  WLA3_RETURN_IF_ERROR(q.Prepared());
  if (bind) q.Bind(*bind);
  std::vector<AttemptRecord> out;
  for (;;) {
    WLA3_ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    AttemptRecord a;
    a.id = q.Text(0);
    a.job_id = q.Text(1);
    a.stage_index = int(q.Int(2));
    a.number = int(q.Int(3));
    a.generation = uint32_t(q.Int(4));
    a.state = q.Text(5);
    a.message = q.Text(6);
    a.started_ms = q.Int(7);
    a.ended_ms = q.Int(8);
    out.push_back(std::move(a));
  }
  for (auto& a : out) WLA3_RETURN_IF_ERROR(LoadRanks(db, a));
  return out;
}
}  // namespace

Expected<std::vector<AttemptRecord>> JobStore::AttemptsOf(const std::string& job_id) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  return QueryAttempts(db_, "job_id = ?", &job_id);
}

Expected<std::vector<AttemptRecord>> JobStore::RunningAttempts() {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  return QueryAttempts(db_, "state = 'running'", nullptr);
}

}  // namespace wla3::coordinator
