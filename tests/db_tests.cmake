# The SQLite store (db/): migrations, every repository call, crash recovery, and the step
# writer thread (batching, an unwritable database, shutdown). Real files under /tmp.
find_package(SQLite3 REQUIRED)  # the tests open a second connection to lock or age the file
reach_test(test_db_store
  SOURCES unit/test_db_store.cpp
  LIBS reach_db SQLite::SQLite3
  LABELS unit)
reach_test(test_db_writer
  SOURCES unit/test_db_writer.cpp
  LIBS reach_db SQLite::SQLite3
  LABELS integration)
target_include_directories(test_db_store PRIVATE ${PROJECT_SOURCE_DIR}/db/src)  # reason_for()
