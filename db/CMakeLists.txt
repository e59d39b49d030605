# reach_db: the SQLite store (migrations embedded at build time) and the step writer thread.
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)

# The numbered migrations are compiled into the library so the binary works from any
# directory. CONFIGURE_DEPENDS re-globs when a file is added; DEPENDS regenerates on edits.
file(GLOB REACH_DB_MIGRATIONS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/migrations/*.sql)
list(SORT REACH_DB_MIGRATIONS)
set(REACH_DB_MIGRATIONS_CPP ${CMAKE_CURRENT_BINARY_DIR}/embedded_migrations.cpp)
add_custom_command(
  OUTPUT ${REACH_DB_MIGRATIONS_CPP}
  COMMAND ${CMAKE_COMMAND} "-DOUT=${REACH_DB_MIGRATIONS_CPP}" "-DFILES=${REACH_DB_MIGRATIONS}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_migrations.cmake
  DEPENDS ${REACH_DB_MIGRATIONS} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_migrations.cmake
  COMMENT "Embedding db/migrations/*.sql"
  VERBATIM)

add_library(reach_db
  src/sqlite.cpp
  src/migrations.cpp
  src/store.cpp
  src/writer.cpp
  ${REACH_DB_MIGRATIONS_CPP})
target_include_directories(reach_db PUBLIC include PRIVATE src)
target_link_libraries(reach_db
  PUBLIC reach_core nlohmann_json::nlohmann_json
  PRIVATE SQLite::SQLite3 Threads::Threads)
