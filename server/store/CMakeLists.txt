# jamflow_store: the SQLite job store (schema/queue.sql, embedded at build time).
find_package(SQLite3 REQUIRED)

# The schema is data: embed schema/queue.sql verbatim so the library applies it at open.
set(_jamflow_queue_sql ${CMAKE_SOURCE_DIR}/schema/queue.sql)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_jamflow_queue_sql})
file(READ ${_jamflow_queue_sql} JAMFLOW_QUEUE_SQL)
configure_file(src/queue_sql.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/queue_sql.hpp @ONLY)

add_library(jamflow_store STATIC
  src/sqlite_handle.cpp
  src/reader_pool.cpp
  src/job_store.cpp
)
target_include_directories(jamflow_store
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(jamflow_store
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE SQLite::SQLite3 jamflow_kernel jamflow_common)
