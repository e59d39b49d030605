# cmake -DOUT=<file.cpp> -DSQLITE=<a.sql;b.sql> -DPOSTGRESQL=<a.sql;b.sql> -P embed_migrations.cmake
# Writes a .cpp defining reach::db::detail::embedded_migration_files(dialect): {name, sql} pairs.
function(embed var files)
  set(body "")
  foreach(f ${files})
    get_filename_component(name ${f} NAME)
    file(READ ${f} sql)
    string(FIND "${sql}" ")reach_sql\"" clash)
    if(NOT clash EQUAL -1)
      message(FATAL_ERROR "${f} contains the raw-string delimiter )reach_sql\"")
    endif()
    string(APPEND body "      {\"${name}\", R\"reach_sql(${sql})reach_sql\"},\n")
  endforeach()
  set(${var} "${body}" PARENT_SCOPE)
endfunction()
embed(sqlite_body "${SQLITE}")
embed(postgresql_body "${POSTGRESQL}")
file(WRITE ${OUT}.tmp
"// Generated from db/migrations by db/cmake/embed_migrations.cmake. Do not edit.
#include \"migrations.hpp\"

namespace reach::db::detail {
const std::vector<std::pair<std::string, std::string>>& embedded_migration_files(Dialect d) {
  static const std::vector<std::pair<std::string, std::string>> sqlite = {
${sqlite_body}  };
  static const std::vector<std::pair<std::string, std::string>> postgresql = {
${postgresql_body}  };
  return d == Dialect::postgresql ? postgresql : sqlite;
}
}  // namespace reach::db::detail
")
file(COPY_FILE ${OUT}.tmp ${OUT} ONLY_IF_DIFFERENT)
file(REMOVE ${OUT}.tmp)
