# jamflow_common: the few pieces the server, the worker and the CLI share (the token file
# reader, the stop-signal flag, the operator log line, the one-server lock, file I/O). Depends on no project code, so the CLI may link it.
add_library(jamflow_common STATIC
  src/token_file.cpp
  src/stop_signal.cpp
  src/file_identity.cpp
  src/exclusive_lock.cpp
  src/log.cpp
  src/file_io.cpp
)
target_include_directories(jamflow_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
