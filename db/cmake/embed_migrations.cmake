# cmake -DOUT=<file.cpp> -DFILES=<a.sql;b.sql> -P embed_migrations.cmake
# Writes a .cpp defining reach::db::detail::embedded_migration_files(): {name, sql} pairs.
set(body "")
foreach(f ${FILES})
  get_filename_component(name ${f} NAME)
  file(READ ${f} sql)
  string(FIND "${sql}" ")reach_sql\"" clash)
  if(NOT clash EQUAL -1)
    message(FATAL_ERROR "${f} contains the raw-string delimiter )reach_sql\"")
  endif()
  string(APPEND body "      {\"${name}\", R\"reach_sql(${sql})reach_sql\"},\n")
endforeach()
file(WRITE ${OUT}.tmp
"// Generated from db/migrations by db/cmake/embed_migrations.cmake. Do not edit.
#include \"migrations.hpp\"

namespace reach::db::detail {
const std::vector<std::pair<std::string, std::string>>& embedded_migration_files() {
  static const std::vector<std::pair<std::string, std::string>> files = {
${body}  };
  return files;
}
}  // namespace reach::db::detail
")
file(COPY_FILE ${OUT}.tmp ${OUT} ONLY_IF_DIFFERENT)
file(REMOVE ${OUT}.tmp)
