# reach_db: the store on SQLite (the embedded default) or PostgreSQL (libpq), the migrations of
# both dialects embedded at build time, and the step writer thread.
find_package(SQLite3 REQUIRED)
find_package(PostgreSQL REQUIRED)
find_package(Threads REQUIRED)

# The numbered migrations are compiled into the library so the binary works from any
# directory. CONFIGURE_DEPENDS re-globs when a file is added; DEPENDS regenerates on edits.
file(GLOB REACH_DB_SQLITE_MIGRATIONS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/migrations/sqlite/*.sql)
file(GLOB REACH_DB_POSTGRESQL_MIGRATIONS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/migrations/postgresql/*.sql)
list(SORT REACH_DB_SQLITE_MIGRATIONS)
list(SORT REACH_DB_POSTGRESQL_MIGRATIONS)
set(REACH_DB_MIGRATIONS_CPP ${CMAKE_CURRENT_BINARY_DIR}/embedded_migrations.cpp)
add_custom_command(
  OUTPUT ${REACH_DB_MIGRATIONS_CPP}
  COMMAND ${CMAKE_COMMAND} "-DOUT=${REACH_DB_MIGRATIONS_CPP}" "-DSQLITE=${REACH_DB_SQLITE_MIGRATIONS}"
          "-DPOSTGRESQL=${REACH_DB_POSTGRESQL_MIGRATIONS}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_migrations.cmake
  DEPENDS ${REACH_DB_SQLITE_MIGRATIONS} ${REACH_DB_POSTGRESQL_MIGRATIONS}
          ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_migrations.cmake
  COMMENT "Embedding db/migrations/{sqlite,postgresql}/*.sql"
  VERBATIM)

add_library(reach_db
  src/backend.cpp
  src/sqlite.cpp
  src/postgresql.cpp
  src/migrations.cpp
  src/store_open.cpp
  src/store_servers.cpp
  src/store_subjects.cpp
  src/store_recordings.cpp
  src/store_calibrations.cpp
  src/store_models.cpp
  src/store_sessions.cpp
  src/store_steps.cpp
  src/writer.cpp
  ${REACH_DB_MIGRATIONS_CPP})
target_include_directories(reach_db PUBLIC include PRIVATE src)
target_link_libraries(reach_db
  PUBLIC reach_core nlohmann_json::nlohmann_json
  PRIVATE SQLite::SQLite3 PostgreSQL::PostgreSQL Threads::Threads)
