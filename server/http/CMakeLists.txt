# jamflow-server: the HTTP API over the job store and the analysis (docs/api.md).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(CLI11 REQUIRED)
# The result schema is data: embedded verbatim, complete results are checked against it.
set(_jamflow_result_schema ${CMAKE_SOURCE_DIR}/schema/result.schema.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_jamflow_result_schema})
file(READ ${_jamflow_result_schema} JAMFLOW_RESULT_SCHEMA)
configure_file(src/result_schema.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/result_schema.hpp @ONLY)
add_library(jamflow_server_lib STATIC
  src/views.cpp
  src/query_number.cpp
  src/request_guard.cpp
  src/guarded_listener.cpp
  src/lease_api.cpp
  src/state_upload.cpp
  src/result_check.cpp
  src/continuum_view.cpp
  src/route_table.cpp
  src/api_replies.cpp
  src/api_context.cpp
  src/sweep_routes.cpp
  src/analysis_routes.cpp
  src/job_routes.cpp
  src/health_routes.cpp
  src/api_server.cpp
  src/cli.cpp
  src/dashboard.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/dashboard_assets.cpp
)
target_include_directories(jamflow_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_BINARY_DIR}/generated)
# The kernel is linked for parse_scene/canonical_text only (validation of every scene).
target_link_libraries(jamflow_server_lib
  PUBLIC jamflow_store jamflow_analysis jamflow_sweep jamflow_search nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE jamflow_kernel jamflow_common PkgConfig::HTTPLIB CLI11::CLI11)
add_executable(jamflow-server main.cpp)
target_link_libraries(jamflow-server PRIVATE jamflow_server_lib)

# The dashboard (web/, docs/dashboard.md): built with Node.js when web/node_modules is there
# (npm ci) and embedded as bytes; checked at every build, so npm ci needs no reconfigure.
find_program(JAMFLOW_NODE NAMES node nodejs)
option(JAMFLOW_DASHBOARD "Embed the web dashboard in jamflow-server when Node.js and web/node_modules are present" ON)
add_custom_target(jamflow_dashboard_assets
  COMMAND ${CMAKE_COMMAND} -DWEB_DIR=${PROJECT_SOURCE_DIR}/web -DOUT_DIR=${CMAKE_CURRENT_BINARY_DIR}/dashboard
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/dashboard_assets.cpp -DNODE=${JAMFLOW_NODE} -DENABLED=${JAMFLOW_DASHBOARD}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/dashboard_assets.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/dashboard_assets.cpp
  COMMENT "dashboard: build web/ and embed it"
  VERBATIM)
add_dependencies(jamflow_server_lib jamflow_dashboard_assets)
