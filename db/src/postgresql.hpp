#pragma once
// The PostgreSQL backend through libpq (libpq-fe.h stays out of the public headers).
#include <string>
#include <string_view>
#include <vector>

namespace reach::db::detail {

// The DbError reason for a SQLSTATE: constraint (class 23), busy (40001, 40P01, 55P03),
// unwritable (classes 08 and 53, 57P01..57P03, 25006) or sql.
std::string reason_for_sqlstate(std::string_view sqlstate);
// SQLite's "?N" parameters as PostgreSQL's "$M" (outside quoted text), numbered 1, 2, ... in the
// order of their first use: PostgreSQL refuses a statement with an unused parameter, whose type
// it cannot tell, and the store's filtered queries leave gaps. slot_of[N] gets M (0: unused).
std::string renumber_parameters(std::string_view sql, std::vector<int>& slot_of);

}  // namespace reach::db::detail
