#pragma once
// The SQLite backend (sqlite3.h stays out of the public headers): one file in WAL mode,
// foreign keys on, a busy timeout.
#include <string>

namespace reach::db::detail {

// The DbError reason for an SQLite result code: constraint, unwritable, busy or sql.
std::string reason_for(int rc);

}  // namespace reach::db::detail
