// The job store's records beside the jobs (job_store.h): artifacts, events and the
// metric history, each kept to its bound per job. Jobs, stages and attempts are
// job_store.cc's.
#include <sqlite3.h>

#include <utility>

#include "sqlite_statement.h"
#include "wla3/common/check.h"
#include "wla3/coordinator/job_store.h"

namespace wla3::coordinator {

using store_sql::Stmt;
using store_sql::StoreName;

Status JobStore::AddArtifact(const ArtifactRecord& a) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  Stmt q(db_,
         "INSERT OR REPLACE INTO artifacts(job_id, stage_idx, attempt_id, kind, path, sha256, "
         "size, producer, created_ms) VALUES(?,?,?,?,?,?,?,?,?)");
  WLA3_RETURN_IF_ERROR(q.Prepared());
  q.Bind(a.job_id)
      .Bind(a.stage_index)
      .Bind(a.attempt_id)
      .Bind(a.kind)
      .Bind(a.path)
      .Bind(a.sha256)
      .Bind(a.size)
      .Bind(a.producer)
      .Bind(a.created_ms);
  return q.Run();
}

Expected<std::vector<ArtifactRecord>> JobStore::ArtifactsOf(const std::string& job_id) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  Stmt q(db_,
         "SELECT job_id, stage_idx, attempt_id, kind, path, sha256, size, producer, created_ms "
         "FROM artifacts WHERE job_id = ? ORDER BY created_ms, path");
  WLA3_RETURN_IF_ERROR(q.Prepared());
  q.Bind(job_id);
  std::vector<ArtifactRecord> out;
  for (;;) {
    WLA3_ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    ArtifactRecord a;
    a.job_id = q.Text(0);
    a.stage_index = int(q.Int(1));
    a.attempt_id = q.Text(2);
    a.kind = q.Text(3);
    a.path = q.Text(4);
    a.sha256 = q.Text(5);
    a.size = q.Int(6);
    a.producer = q.Text(7);
    a.created_ms = q.Int(8);
    out.push_back(std::move(a));
  }
  return out;
}

Status JobStore::AddEvent(const std::string& job_id, const std::string& kind,
                          const std::string& message, int64_t now_ms) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  Stmt q(db_, "INSERT INTO events(job_id, time_ms, kind, message) VALUES(?,?,?,?)");
  WLA3_RETURN_IF_ERROR(q.Prepared());
  q.Bind(job_id).Bind(now_ms).Bind(kind).Bind(message);
  WLA3_RETURN_IF_ERROR(q.Run());
  // Keep the first event and the newest max - 1: the event at offset max - 1 from the
  // newest (NULL while there are fewer) and everything older, but the first, go.
  Stmt trim(
      db_,
      "DELETE FROM events WHERE job_id = ?1 AND "
      "seq > (SELECT MIN(seq) FROM events WHERE job_id = ?1) AND "
      "seq <= (SELECT seq FROM events WHERE job_id = ?1 ORDER BY seq DESC LIMIT 1 OFFSET ?2)");
  WLA3_RETURN_IF_ERROR(trim.Prepared());
  trim.Bind(job_id).Bind(int64_t(max_events_per_job_ - 1));
  return trim.Run();
}

void JobStore::set_max_events_per_job(int n) {
  WLA3_CHECK(n >= 2) << "max_events_per_job " << n;
  std::lock_guard<std::recursive_mutex> lock(mu_);
  max_events_per_job_ = n;
}

Expected<std::vector<EventRecord>> JobStore::EventsOf(const std::string& job_id, int64_t after_seq,
                                                      int limit) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  std::string sql =
      "SELECT seq, job_id, time_ms, kind, message FROM events WHERE job_id = ? AND seq > ? "
      "ORDER BY seq";
  if (limit > 0) sql += " LIMIT " + std::to_string(limit);
  Stmt q(db_, sql.c_str());
  WLA3_RETURN_IF_ERROR(q.Prepared());
  q.Bind(job_id).Bind(after_seq);
  std::vector<EventRecord> out;
  for (;;) {
    WLA3_ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    EventRecord e;
    e.seq = q.Int(0);
    e.job_id = q.Text(1);
    e.time_ms = q.Int(2);
    e.kind = q.Text(3);
    e.message = q.Text(4);
    out.push_back(std::move(e));
  }
  return out;
}

Expected<bool> JobStore::AddMetricRow(const std::string& job_id, const MetricRow& row, int max_rows,
                                      bool keep) {
  WLA3_CHECK(max_rows >= 4) << "AddMetricRow: max_rows " << max_rows;
  std::lock_guard<std::recursive_mutex> lock(mu_);
  Stmt span(db_,
            "SELECT COUNT(*), COALESCE(MIN(step), 0), COALESCE(MAX(step), 0) FROM metrics "
            "WHERE job_id = ? AND stage_idx = ?");
  WLA3_RETURN_IF_ERROR(span.Prepared());
  span.Bind(job_id).Bind(row.stage_index);
  WLA3_ASSIGN_OR_RETURN(bool got, span.Step());
  const int64_t count = got ? span.Int(0) : 0;
  const int64_t first = got ? span.Int(1) : 0, last = got ? span.Int(2) : 0;
  // Past half the budget, rows come no closer together than those already kept, so
  // that a long stage's history stays even rather than crowding its last minutes.
  if (!keep && count >= max_rows / 2 && row.step > last && (row.step - last) * count < last - first)
    return false;
  Stmt put(db_,
           "INSERT OR REPLACE INTO metrics(job_id, stage_idx, step, time_ms, metrics_json) "
           "VALUES(?,?,?,?,?)");
  WLA3_RETURN_IF_ERROR(put.Prepared());
  put.Bind(job_id).Bind(row.stage_index).Bind(row.step).Bind(row.time_ms).Bind(row.metrics_json);
  WLA3_RETURN_IF_ERROR(put.Run());
  if (count + 1 > max_rows) {
    Stmt thin(db_,
              "DELETE FROM metrics WHERE rowid IN (SELECT rowid FROM (SELECT rowid, "
              "ROW_NUMBER() OVER (ORDER BY step) AS n, COUNT(*) OVER () AS c FROM metrics "
              "WHERE job_id = ? AND stage_idx = ?) WHERE n % 2 = 0 AND n < c)");
    WLA3_RETURN_IF_ERROR(thin.Prepared());
    thin.Bind(job_id).Bind(row.stage_index);
    WLA3_RETURN_IF_ERROR(thin.Run());
  }
  return true;
}

Expected<std::vector<MetricRow>> JobStore::MetricsOf(const std::string& job_id, int stage_index) {
  std::lock_guard<std::recursive_mutex> lock(mu_);
  Stmt q(db_,
         "SELECT stage_idx, step, time_ms, metrics_json FROM metrics WHERE job_id = ? AND "
         "(? < 0 OR stage_idx = ?) ORDER BY stage_idx, step");
  WLA3_RETURN_IF_ERROR(q.Prepared());
  q.Bind(job_id).Bind(stage_index).Bind(stage_index);
  std::vector<MetricRow> out;
  for (;;) {
    WLA3_ASSIGN_OR_RETURN(bool row, q.Step());
    if (!row) break;
    MetricRow m;
    m.stage_index = int(q.Int(0));
    m.step = q.Int(1);
    m.time_ms = q.Int(2);
    m.metrics_json = q.Text(3);
    out.push_back(std::move(m));
  }
  return out;
}

}  // namespace wla3::coordinator
