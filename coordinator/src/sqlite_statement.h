// The job store's SQLite statements (job_store.cc and job_store_log.cc; private to the
// coordinator): a prepared statement with positional binds, finalized on destruction,
// whose errors name the store's file.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <string>

#include "wla3/common/status.h"

namespace wla3::coordinator::store_sql {

inline std::string StoreName(sqlite3* db) {
  const char* path = sqlite3_db_filename(db, "main");
  return path != nullptr && *path != '\0' ? std::string("job store ") + path : "job store";
}

// A prepared statement with positional binds; finalized on destruction.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    rc_ = sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr);
  }
  ~Stmt() { sqlite3_finalize(stmt_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  Status Prepared() const {
    if (rc_ == SQLITE_OK) return Status::Ok();
    return Status::Internal(std::string("job store: prepare: ") + sqlite3_errmsg(db_));
  }
  Stmt& Bind(const std::string& v) {
    sqlite3_bind_text(stmt_, ++n_, v.data(), int(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& Bind(int64_t v) {
    sqlite3_bind_int64(stmt_, ++n_, v);
    return *this;
  }
  Stmt& Bind(int v) { return Bind(int64_t{v}); }
  Stmt& Bind(uint32_t v) { return Bind(int64_t{v}); }
  Stmt& BindNullIfEmpty(const std::string& v) {
    if (v.empty()) {
      sqlite3_bind_null(stmt_, ++n_);
      return *this;
    }
    return Bind(v);
  }
  // SQLITE_ROW: true, SQLITE_DONE: false, else an error.
  Expected<bool> Step() {
    int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    return Status(rc == SQLITE_CONSTRAINT ? Code::kAlreadyExists : Code::kIoError,
                  StoreName(db_) + ": " + sqlite3_errmsg(db_));
  }
  Status Run() {
    auto r = Step();
    return r.ok() ? Status::Ok() : r.status();
  }
  std::string Text(int col) {
    const unsigned char* t = sqlite3_column_text(stmt_, col);
    return t ? std::string(reinterpret_cast<const char*>(t), sqlite3_column_bytes(stmt_, col))
             : std::string();
  }
  int64_t Int(int col) { return sqlite3_column_int64(stmt_, col); }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  int rc_ = SQLITE_OK;
  int n_ = 0;
};

}  // namespace wla3::coordinator::store_sql
