# The store (db/) on both engines: migrations, every repository call, crash recovery, several
# servers on one database (heartbeats, owners, a silent server's work recovered once), and the
# step writer thread (batching, a locked or read-only database, shutdown). SQLite on real files
# under /tmp; PostgreSQL on a real server that the fixture db.postgresql_server_start starts
# from Debian's postgresql package (tests/support/pg_test_server.sh: initdb into /tmp, Unix
# socket only) and db.postgresql_server_stop stops. When it cannot start one, the fixture and
# every PostgreSQL test fail saying why. A test binary run by hand starts a server of its own.
find_package(SQLite3 REQUIRED)  # the tests open a second connection to lock or age the file
find_package(PostgreSQL REQUIRED)
reach_test(test_db_store
  SOURCES unit/test_db_store.cpp unit/test_db_store_runs.cpp unit/test_db_servers.cpp support/pg_test_db.cpp
  LIBS reach_db SQLite::SQLite3 PostgreSQL::PostgreSQL
  LABELS unit)
reach_test(test_db_writer
  SOURCES unit/test_db_writer.cpp support/pg_test_db.cpp
  LIBS reach_db SQLite::SQLite3 PostgreSQL::PostgreSQL
  LABELS integration)
target_include_directories(test_db_store PRIVATE ${PROJECT_SOURCE_DIR}/db/src)  # the result-code mappings

set(REACH_PG_TEST_STATE ${CMAKE_CURRENT_BINARY_DIR}/pg_test_server.state)
add_test(NAME db.postgresql_server_start
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/support/pg_test_server.sh start ${REACH_PG_TEST_STATE})
add_test(NAME db.postgresql_server_stop
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/support/pg_test_server.sh stop ${REACH_PG_TEST_STATE})
set_tests_properties(db.postgresql_server_start PROPERTIES FIXTURES_SETUP db_postgresql LABELS "unit;integration")
set_tests_properties(db.postgresql_server_stop PROPERTIES FIXTURES_CLEANUP db_postgresql LABELS "unit;integration")
# The discovered PostgreSQL cases (Suite.Case/postgresql ..., PostgresqlStoreTest.*) need the server.
set(pg_props ${CMAKE_CURRENT_BINARY_DIR}/db_postgresql_tests.cmake)
file(WRITE ${pg_props} "
foreach(t IN LISTS test_db_store_TESTS test_db_writer_TESTS)
  if(t MATCHES \"/postgresql( |$)|^PostgresqlStoreTest[.]\")
    set_tests_properties(\${t} PROPERTIES FIXTURES_REQUIRED db_postgresql
                         ENVIRONMENT REACH_TEST_PG_STATE=${REACH_PG_TEST_STATE})
  endif()
endforeach()
")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${pg_props})
# `reach export --bids` of a store a real `reach serve` made on that server (--db URL --var DIR).
add_test(NAME export.bids_from_postgresql
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/export_bids.py $<TARGET_FILE:reach> --postgresql)
set_tests_properties(export.bids_from_postgresql PROPERTIES LABELS "integration" TIMEOUT 600
                     FIXTURES_REQUIRED db_postgresql ENVIRONMENT REACH_TEST_PG_STATE=${REACH_PG_TEST_STATE})
