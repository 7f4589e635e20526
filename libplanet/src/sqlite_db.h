// Small RAII helpers over SQLite's C API for the archive store and writer.
#pragma once

#include <sqlite3.h>

#include <cstring>
#include <stdexcept>
#include <string>

#include "planet/error.h"

namespace planet::detail {

// SQLite's message for the last error on `db`, with the operating system's
// reason where there is one ("disk I/O error (File too large)").
inline std::string SqliteError(sqlite3* db) {
  if (!db) return "out of memory";
  std::string why = sqlite3_errmsg(db);
  // The system error is kept from the last failed system call: only I/O
  // failures are explained by it.
  const int code = sqlite3_errcode(db) & 0xff, err = sqlite3_system_errno(db);
  if (err != 0 && (code == SQLITE_IOERR || code == SQLITE_FULL || code == SQLITE_CANTOPEN)) {
    why += std::string(" (") + std::strerror(err) + ")";
  }
  return why;
}

// An open database; throws InputError naming the file when it cannot open.
struct Db {
  sqlite3* db = nullptr;
  std::string path;
  Db(const std::string& p, int flags) : path(p) {
    if (sqlite3_open_v2(p.c_str(), &db, flags, nullptr) != SQLITE_OK) {
      const std::string why = SqliteError(db);
      sqlite3_close(db);
      db = nullptr;
      throw InputError("cannot open SQLite archive '" + p + "': " + why);
    }
    sqlite3_busy_timeout(db, 10000);
  }
  ~Db() { sqlite3_close(db); }
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;
  void Exec(const std::string& sql) const {
    char* err = nullptr;
    if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
      const std::string why = SqliteError(db);
      sqlite3_free(err);
      throw std::runtime_error("SQLite '" + path + "': " + why + " (in: " + sql + ")");
    }
  }
};

// A prepared statement; throws InputError when the SQL does not prepare
// (a table or column the file lacks).
struct Stmt {
  sqlite3_stmt* s = nullptr;
  Stmt(const Db& db, const char* sql) {
    if (sqlite3_prepare_v2(db.db, sql, -1, &s, nullptr) != SQLITE_OK) {
      throw InputError("SQLite '" + db.path + "': " + SqliteError(db.db));
    }
  }
  ~Stmt() { sqlite3_finalize(s); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
};

}  // namespace planet::detail
